"""Flies Vehicles against FakeAutopilots in lockstep through the real driver and channels,
over zero-latency fake links (synchronous delivery), all in one asyncio loop."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass, field

from fake_autopilot import FAKE_SITE, FakeAutopilot

from gcs.clock import SimClock
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.fake_link import FakeLink
from gcs.vehicle.config import Phase, VehicleConfig
from gcs.vehicle.driver import LockstepDriver, VehicleLink
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.state_machine import Vehicle

DT_S = 0.02


@dataclass
class Flight:
    clock: SimClock
    vehicles: list[Vehicle]
    autopilots: list[FakeAutopilot]
    links: list[VehicleLink]
    ends: list[FakeLink]
    sent: list[list[bytes]] = field(default_factory=list)  # per vehicle, everything sent
    phases: list[list[Phase]] = field(default_factory=list)  # per vehicle, phases in order

    @classmethod
    def make(
        cls,
        configs: list[VehicleConfig],
        autopilots: list[FakeAutopilot],
        loss: float = 0.0,
        seed: int = 0,
        site: SiteReference | None = None,
    ) -> Flight:
        """`site`: the mission frame's reference; by default the fakes' world origin."""
        clock = SimClock()
        site = site or SiteReference(site=FAKE_SITE)
        flight = cls(clock, [], autopilots, [], [])
        for i, (config, ap) in enumerate(zip(configs, autopilots, strict=True)):
            gcs_end, ap_end = FakeLink.pair(loss=loss, seed=seed + i)
            log: list[bytes] = []
            ap_end.set_receiver(lambda data, ap=ap, end=ap_end, log=log: _vehicle_rx(ap, end, log, data))
            vehicle = Vehicle(config, clock, frame=VehicleFrame(config.name, site))
            flight.vehicles.append(vehicle)
            flight.links.append(VehicleLink(vehicle, MavlinkChannel(gcs_end, clock)))
            flight.ends.append(ap_end)
            flight.sent.append(log)
            flight.phases.append([vehicle.phase])
        return flight

    def run(self, max_periods: int, each: Callable[[float], bool | None] | None = None) -> float:
        """Fly until `each(t)` returns True or max_periods pass; returns the last period end."""
        return asyncio.run(self._run(max_periods, each))

    async def _run(self, max_periods: int, each) -> float:
        driver = LockstepDriver(self.links, self.clock, report_wait_s=0.01, stall_timeout_s=0.2)
        t_s = self.clock.now_s()
        for _ in range(max_periods):
            for ap, end in zip(self.autopilots, self.ends, strict=True):
                frames = ap.period(DT_S)
                for raw in frames[:-1]:
                    end.send(raw)
                if frames:  # the period request, last, is never lost (as in firmware_sim)
                    end.send_reliably(frames[-1])
            t_s = await driver.next_period()
            stop = each(t_s) if each else None
            driver.finish_period(t_s)
            for vehicle, phases in zip(self.vehicles, self.phases, strict=True):
                if phases[-1] is not vehicle.phase:
                    phases.append(vehicle.phase)
            if stop:
                break
        return t_s


def _vehicle_rx(ap: FakeAutopilot, end: FakeLink, log: list[bytes], data: bytes) -> None:
    log.append(data)
    for reply in ap.receive(data):
        end.send(reply)


def config(name: str = "f1", sysid: int | None = 1, **kw) -> VehicleConfig:
    return VehicleConfig(name=name, sysid=sysid, start_ned_m=(2.0, 1.0, -3.0), lockstep=True, **kw)


def fly_to_ready(flight: Flight, max_periods: int = 1500) -> float:
    return flight.run(max_periods, lambda t: all(v.phase is Phase.READY for v in flight.vehicles))
