"""Lockstep (docs/lockstep.md): determinism, pacing by the client, timeout of a silent client."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Iterator

import pytest
from pymavlink.dialects.v20 import common as mavlink
from sim_lockstep_client import LockstepClient
from sim_testkit import FleetThread, fleet_config

from firmware_sim.config import ClockConfig, ImpairmentConfig

M = mavlink
pytestmark = pytest.mark.timeout(60)
PERIOD_MS = 20


def _command(i: int, command: int, *params: float) -> M.MAVLink_message:
    p = [*params, *[0.0] * (7 - len(params))]
    return M.MAVLink_command_long_message(i + 1, 1, command, 0, *p)


def flight_script(i: int, t_s: float) -> list[M.MAVLink_message]:
    """Arm, take off, fly offboard attitude setpoints, land: keyed on simulated time only."""
    tick = round(t_s * 1000 / PERIOD_MS)
    nan = math.nan
    if tick == 25:
        return [_command(i, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)]
    if tick == 30:
        return [_command(i, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan)]
    out = []
    if 380 <= tick < 480:  # after PX4 SIH's 4 s on the ground and the climb
        roll = 0.1 * math.sin(tick / 10) * (1 if i == 0 else -1)
        q = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
        out.append(M.MAVLink_set_attitude_target_message(0, i + 1, 1, 7, q, 0, 0, 0, 0.5))
    if tick == 390:
        out.append(_command(i, M.MAV_CMD_DO_SET_MODE, 1, 6, 0))
    if tick == 480:
        out.append(_command(i, M.MAV_CMD_NAV_LAND))
    return out


@contextlib.contextmanager
def lockstep_session(n: int, timeout_ms: int, script, seed: int = 0,
                     **vehicle: object) -> Iterator[tuple[FleetThread, LockstepClient]]:
    clock = ClockConfig(mode="lockstep", lockstep_period_ms=PERIOD_MS,
                        lockstep_timeout_ms=timeout_ms)
    config = dataclasses.replace(fleet_config(n, clock, **vehicle), seed=seed)
    client = LockstepClient(config.network.api_remote_base_port, n, script)
    try:
        with FleetThread(config) as fleet:
            yield fleet, client
    finally:
        client.close()


def _run(seed: int, t_end_s: float, impairment: ImpairmentConfig) -> list[list[bytes]]:
    with lockstep_session(2, 2000, flight_script, seed, impairment=impairment,
                          paper_disturbance=True) as (fleet, client):
        client.run_until(t_end_s)
        truth = fleet.truth(0)
        assert truth.armed and truth.pos_ned_m[2] < -1.0  # it really flew
        assert fleet.fleet.lockstep.timeouts == 0
    return client.received


def test_two_lockstep_runs_with_the_same_seed_are_identical_byte_for_byte() -> None:
    impaired = ImpairmentConfig(loss_prob=0.05, latency_ms=15, jitter_ms=10, duplicate_prob=0.05)
    first = _run(7, 10.2, impaired)
    second = _run(7, 10.2, impaired)
    assert [len(r) for r in first] == [len(r) for r in second]
    assert first == second
    other_seed = _run(8, 7.0, impaired)
    assert other_seed != first  # the seed drives the impairments


def test_lockstep_runs_faster_than_real_time_and_waits_for_the_client() -> None:
    with lockstep_session(1, 300, lambda i, t: []) as (fleet, client):
        start = time.monotonic()
        client.run_until(5.0)
        wall = time.monotonic() - start
        assert wall < 5.0 / 2, f"lockstep ran at only {5.0 / wall:.1f}x real time"
        # The client is gone: the fleet holds t for a timeout per period, three times, then
        # drops it from the wait set and paces itself (speed 1).
        held_at = fleet.sim_time_s()
        time.sleep(0.2)
        assert fleet.sim_time_s() == held_at
        time.sleep(1.2)
        assert fleet.run(lambda: fleet.fleet.lockstep.wait_set) == set()
        resumed = fleet.sim_time_s()
        time.sleep(0.3)
        assert fleet.sim_time_s() > resumed + 0.1


def test_a_killed_vehicle_leaves_the_wait_set_without_costing_a_timeout() -> None:
    with lockstep_session(2, 2000, lambda i, t: []) as (fleet, client):
        client.run_until(0.5)
        assert fleet.run(lambda: set(fleet.fleet.lockstep.wait_set)) == {0, 1}
        fleet.run(lambda: fleet.fleet.kill(1))
        start = time.monotonic()
        client.run_until(2.5, vehicles=[0])
        assert time.monotonic() - start < 2.0  # not a single 2 s timeout
        assert fleet.fleet.lockstep.wait_set == {0}
        assert fleet.fleet.lockstep.timeouts == 0


def test_held_at_start_the_fleet_waits_for_a_late_client_and_shows_it_t_0_first() -> None:
    clock = ClockConfig(
        mode="lockstep", lockstep_period_ms=PERIOD_MS, lockstep_timeout_ms=200, lockstep_hold_at_start=True
    )
    config = fleet_config(2, clock)
    with FleetThread(config) as fleet:
        time.sleep(0.5)  # no client yet: its first requests go nowhere
        assert fleet.sim_time_s() == 0.0
        client = LockstepClient(config.network.api_remote_base_port, 2, lambda i, t: [])
        try:
            client.run_until(1.0)
        finally:
            client.close()
        assert fleet.fleet.lockstep.timeouts == 0 and fleet.fleet.lockstep.wait_set == {0, 1}
    parser = M.MAVLink(None)
    for received in client.received:
        first = parser.parse_buffer(received[0])[0]
        assert first.get_type() == "TIMESYNC" and (first.tc1, first.ts1) == (0, 0)
        assert len(received) > 50  # then the telemetry, from t = 0 on
