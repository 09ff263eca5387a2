"""The ground station's link counters and telemetry against the mock fleet's seeded
impairments (loss, jitter that reorders, duplication), over UDP on loopback, in lockstep."""

import asyncio

import pytest
from fleet_kit import fleet_flight

from firmware_sim.config import ImpairmentConfig
from firmware_sim.config import VehicleConfig as SimVehicleConfig
from gcs.vehicle.config import VehicleConfig

pytestmark = pytest.mark.timeout(60)
IMPAIRED = ImpairmentConfig(loss_prob=0.05, jitter_ms=30.0, duplicate_prob=0.05)


def test_counters_match_the_impairments_and_no_late_sample_is_applied():
    async def main():
        sim = SimVehicleConfig(impairment=IMPAIRED)
        gcs = VehicleConfig(name="v0", sysid=1, start_ned_m=(2.0, 1.0, -2.5), lockstep=True)
        async with fleet_flight([sim], [gcs]) as f:
            vehicle, link = f.vehicles[0], f.links[0]
            stamps = []

            def note(t_s):
                stamps.append(vehicle.telemetry.pos_time_s)
                return t_s >= 8.0

            await f.run_until(note, max_sim_s=10.0)
            truth = f.fleet.counters(0)
            outbox = f.fleet.vehicles[0].api_link.outbox
            own = link.channel.counters().of(1)
        return truth, outbox.pending_count, own, stamps, vehicle.stale_samples

    truth, in_flight, own, stamps, stale = asyncio.run(main())
    assert truth.tx_impairment_dropped > 50 and truth.tx_impairment_duplicated > 50  # impaired enough
    # Frames still delayed in the fleet's outbox at the end are holes too, as would be a few
    # still unread in our socket; a drop after the last frame received cannot be seen yet.
    assert truth.tx_impairment_dropped - 3 <= own.lost <= truth.tx_impairment_dropped + in_flight + 3
    assert truth.tx_impairment_duplicated - in_flight <= own.duplicated <= truth.tx_impairment_duplicated
    assert own.reordered > 100  # 30 ms of jitter over a few hundred frames a second
    positions = [t for t in stamps if t is not None]
    assert len(positions) > 300 and positions == sorted(positions)  # never back in time
    assert stale > 0  # late and repeated positions and attitudes were there, and dropped
