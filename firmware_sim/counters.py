"""Read-only counters of one vehicle, summed over its links, for tests and the CLI."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

from firmware_sim.mavlink.link import LinkCounters

if TYPE_CHECKING:
    from firmware_sim.vehicle import SimVehicle


@dataclass(frozen=True)
class VehicleCounters:
    rx_datagrams: int
    rx_messages: int
    rx_bad_crc: int
    rx_malformed: int
    rx_other_target: int
    rx_unhandled: int
    handler_errors: int
    tx_messages: int
    tx_datagrams: int
    tx_errors: int
    tx_impairment_dropped: int
    tx_impairment_duplicated: int
    rx_impairment_dropped: int  # lost on the way in (uplink impairments): never seen
    rx_impairment_duplicated: int
    setpoints_accepted: int
    setpoints_rejected: int

    @property
    def rx_dropped(self) -> int:
        return self.rx_bad_crc + self.rx_malformed + self.rx_other_target


def counters_of(vehicle: SimVehicle) -> VehicleCounters:
    sums = {
        f.name: sum(getattr(link.counters, f.name) for link in vehicle.links) for f in fields(LinkCounters)
    }
    return VehicleCounters(
        **sums,
        tx_impairment_dropped=sum(link.outbox.dropped for link in vehicle.links),
        tx_impairment_duplicated=sum(link.outbox.duplicated for link in vehicle.links),
        rx_impairment_dropped=sum(link.inbox.dropped for link in vehicle.links),
        rx_impairment_duplicated=sum(link.inbox.duplicated for link in vehicle.links),
        setpoints_accepted=vehicle.commander.setpoints_accepted,
        setpoints_rejected=vehicle.commander.setpoints_rejected,
    )
