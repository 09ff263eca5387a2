"""The state machine against the real mock fleet over UDP on loopback, in lockstep."""

import asyncio
import hashlib
import math

import pytest
from fleet_kit import all_in, fleet_flight

from firmware_sim.config import VehicleConfig as SimVehicleConfig
from gcs.vehicle.commands import PhaseTimeout, VehicleLost
from gcs.vehicle.config import Phase, VehicleConfig

pytestmark = pytest.mark.timeout(60)
FLIGHT = [
    Phase.DISCOVER, Phase.CONFIGURE, Phase.ARM, Phase.TAKEOFF, Phase.GOTO_START, Phase.READY,
    Phase.MISSION, Phase.LANDING, Phase.DONE,
]  # fmt: skip


def sim_vehicle(i: int, **kw) -> SimVehicleConfig:
    return SimVehicleConfig(spawn_ned_m=(0.0, 2.0 * i, 0.0), **kw)


def gcs_vehicle(i: int, lockstep: bool = True, **kw) -> VehicleConfig:
    start = (2.0, 2.0 * i + 1.0, -2.5 - 0.5 * i)
    return VehicleConfig(name=f"v{i}", sysid=i + 1, start_ned_m=start, lockstep=lockstep, **kw)


def test_three_vehicles_fly_to_start_hold_and_land_disarmed():
    async def main():
        n = 3
        async with fleet_flight([sim_vehicle(i) for i in range(n)], [gcs_vehicle(i) for i in range(n)]) as f:
            traces = [[v.phase] for v in f.vehicles]

            def trace(_t):
                for tr, v in zip(traces, f.vehicles, strict=True):
                    if tr[-1] is not v.phase:
                        tr.append(v.phase)

            await f.run_until(lambda t: trace(t) or all_in(f.vehicles, Phase.READY), max_sim_s=30)
            for i, v in enumerate(f.vehicles):
                truth = f.fleet.truth(i)
                assert math.dist(truth.pos_ned_m, v.config.start_ned_m) < 0.35
                assert v.telemetry.px4_main_mode == 6 and v.telemetry.armed
            ready_s = f.clock.now_s()
            await f.run_until(lambda t: t >= ready_s + 0.5, max_sim_s=60)  # hold on position
            for v in f.vehicles:
                v.start_mission()

            def hover(t):  # the orchestrator's part: level attitude at hover thrust
                trace(t)
                for v in f.vehicles:
                    v.set_attitude_target((1.0, 0.0, 0.0, 0.0), 0.5)
                return t >= ready_s + 1.5

            await f.run_until(hover, max_sim_s=60)
            for i, v in enumerate(f.vehicles):  # flown by our attitude setpoints, still there
                assert f.fleet.vehicles[i].commander.setpoint.__class__.__name__ == "AttitudeSetpoint"
                assert math.dist(f.fleet.truth(i).pos_ned_m, v.config.start_ned_m) < 0.5
            for v in f.vehicles:
                v.request_land()
            await f.run_until(lambda t: trace(t) or all_in(f.vehicles, Phase.DONE), max_sim_s=60)
            for i, (v, link) in enumerate(zip(f.vehicles, f.links, strict=True)):
                assert traces[i] == FLIGHT, v.name
                truth = f.fleet.truth(i)
                assert truth.landed and not truth.armed and v.error is None
                c = link.channel.counters()
                assert c.frames_lost == 0 and c.frames_bad == 0 and c.frames_received > 1000
            assert f.fleet.lockstep.timeouts == 0  # every period was released by our answers

    asyncio.run(main())


def test_failing_pre_arm_checks_fail_that_vehicle_only_naming_the_check():
    async def main():
        sims = [sim_vehicle(0, prearm_ok=False), sim_vehicle(1)]
        async with fleet_flight(sims, [gcs_vehicle(0, prearm_timeout_s=8.0), gcs_vehicle(1)]) as f:
            bad, good = f.vehicles
            await f.run_until(lambda t: good.phase is Phase.READY, max_sim_s=30)
            assert bad.phase is Phase.FAILED
            assert isinstance(bad.error, PhaseTimeout) and bad.error.phase == "ARM"
            # PX4 (and the mock) report the pre-arm bit in health only: a failing check shows
            # as the refused arm's text
            assert str(bad.error) == (
                "vehicle v0: ARM timed out after 8 s waiting for arming"
                " (last: 'Arming denied: preflight checks failed')"
            )
            good.request_land()
            bad.request_land()  # never armed: nothing to land
            await f.run_until(lambda t: good.phase is Phase.DONE, max_sim_s=60)
            assert bad.phase is Phase.FAILED and not f.fleet.truth(1).armed

    asyncio.run(main())


def test_lockstep_flights_are_bit_for_bit_reproducible():
    async def fly_to_ready() -> str:
        digest = hashlib.sha256()

        def tap(direction, t_s, sysid, raw):
            digest.update(f"{direction}{t_s!r}{sysid}".encode() + raw)

        sims, gcs = [sim_vehicle(0), sim_vehicle(1)], [gcs_vehicle(0), gcs_vehicle(1)]
        async with fleet_flight(sims, gcs, tap=tap) as f:
            await f.run_until(lambda t: all_in(f.vehicles, Phase.READY), max_sim_s=30)
        return digest.hexdigest()

    assert asyncio.run(fly_to_ready()) == asyncio.run(fly_to_ready())


# On the wall clock at 4x: beside two lockstep workers on two cores its 3 x 1 s (simulated, 0.75 s
# of wall time) command retries ran out in CONFIGURE (2026-12-17), so it runs in the wall-clock group.
@pytest.mark.wall_clock
def test_realtime_flight_lands_and_answers_timesync_at_once():
    async def main():
        answers = []

        def tap(direction, t_s, sysid, raw):
            if direction == "tx" and int.from_bytes(raw[7:10], "little") == 111:  # TIMESYNC
                answers.append(t_s)

        # speed 4: 50 Hz of wall time is 12.5 Hz of simulated time, still a valid stream
        sims, gcs = [sim_vehicle(0)], [gcs_vehicle(0, lockstep=False)]
        async with fleet_flight(sims, gcs, realtime_speed=4.0, tap=tap) as f:
            (v,) = f.vehicles
            await f.run_until(lambda t: v.phase is Phase.READY, max_sim_s=f.clock.now_s() + 20)
            v.request_land()
            await f.run_until(lambda t: v.phase is Phase.DONE, max_sim_s=f.clock.now_s() + 20)
            assert not f.fleet.truth(0).armed and v.error is None
            # the fleet streams TIMESYNC requests at 10 Hz of sim time: 40 Hz of wall time here
            assert len(answers) > 20

    asyncio.run(main())


def test_a_killed_vehicle_is_lost_and_the_others_land():
    async def main():
        sims, gcs = [sim_vehicle(0), sim_vehicle(1)], [gcs_vehicle(0), gcs_vehicle(1)]
        async with fleet_flight(sims, gcs) as f:
            dead, alive = f.vehicles
            await f.run_until(lambda t: all_in(f.vehicles, Phase.READY), max_sim_s=30)
            f.fleet.kill(0)
            killed_s = f.clock.now_s()
            wall_start = asyncio.get_running_loop().time()
            await f.run_until(lambda t: dead.phase is Phase.LOST, max_sim_s=killed_s + 10)
            # lost 3 s of simulated time after its last heartbeat (1 Hz), waited for only once
            assert isinstance(dead.error, VehicleLost) and 3.0 < dead.error.silent_s < 3.05
            assert 2.0 < f.clock.now_s() - killed_s <= 3.05
            assert asyncio.get_running_loop().time() - wall_start < 5.0
            alive.request_land()
            await f.run_until(lambda t: alive.phase is Phase.DONE, max_sim_s=60)
            assert dead.phase is Phase.LOST and not f.fleet.truth(1).armed

    asyncio.run(main())
