"""MAVSDK (native asyncio binding, unmodified) flies a 3-vehicle fleet: the mock, and real PX4 SIH.

One Mavsdk instance listens on each vehicle's API port (udpin), as it would for SITL instances.
Stopping the offboard stream is done the way a crashed client stops it: the instance is
destroyed; a second instance (a restarted ground station) then lands and disarms. The same
scenario runs against both autopilots through MAVSDK alone; against the mock it also checks the
ground truth and the failsafe's timing inside the autopilot.
"""

from __future__ import annotations

import asyncio
import math
import time
from pathlib import Path

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync
from sim_testkit import fleet_config

from firmware_sim.config import ClockConfig
from firmware_sim.fleet import Fleet
from gcs.autopilot import SIH_DEFAULT_LOCATION
from gcs.autopilot.px4_sih import Px4SihFleet
from gcs.flight.free_ports import free_port_run
from gcs.flight.plan import AircraftPlan
from gcs.mission import load_mission

N = 3
SPEED = 2.0  # simulated seconds per wall second; MAVSDK's own timers run on wall time
MAVSDK_STREAM_PERIOD_S = 0.05  # MAVSDK re-sends offboard setpoints at 20 Hz (wall)
ROLL_DEG, THRUST = 8.0, 0.52


async def _connect(port0: int, n: int = N) -> tuple[Mavsdk, list]:
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    for i in range(n):
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port0 + i}")
    deadline = time.monotonic() + 10
    while len(await mavsdk.get_systems()) < n:
        assert time.monotonic() < deadline, "MAVSDK did not discover every vehicle"
        await asyncio.sleep(0.05)
    systems = {await s.get_system_id(): s for s in await mavsdk.get_systems()}
    assert sorted(systems) == list(range(1, n + 1))
    return mavsdk, [systems[i + 1] for i in range(n)]


async def _first(gen, predicate=lambda _: True, timeout_s: float = 10.0):
    async def scan():
        async for item in gen:
            if predicate(item):
                return item
        raise AssertionError("stream ended")

    return await asyncio.wait_for(scan(), timeout_s)


async def _take_off_and_go_offboard(fleet: Fleet | None, systems: list) -> None:
    for i, system in enumerate(systems):
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        await _first(telemetry.subscribe_health(), lambda h: h.is_armable, timeout_s=20)
        position = await _first(telemetry.subscribe_position())
        assert abs(position.relative_altitude_m) < 1.0  # on the ground (PX4 SIH: its EKF's idea of it)
        await action.arm()
        await _first(telemetry.subscribe_armed(), lambda armed: armed)
        await action.takeoff()
        assert fleet is None or fleet.truth(i).armed
    for system in systems:
        await _first(TelemetryAsync(system).subscribe_position(),
                     lambda p: p.relative_altitude_m > 2.0, timeout_s=20)
    start_east = [fleet.truth(i).pos_ned_m[1] if fleet else None for i in range(len(systems))]
    for system in systems:
        offboard = OffboardAsync(system)
        await offboard.set_attitude(Attitude(ROLL_DEG, 0.0, 0.0, THRUST))
        await offboard.start()
    for i, system in enumerate(systems):
        await _first(TelemetryAsync(system).subscribe_attitude_euler(),
                     lambda e: abs(e.roll_deg - ROLL_DEG) < 0.7 and abs(e.pitch_deg) < 1.0)
        # Rolled right (FRD), the vehicle accelerates east.
        await _first(TelemetryAsync(system).subscribe_velocity_ned(), lambda v: v.east_m_s > 0.3)
        assert fleet is None or fleet.truth(i).pos_ned_m[1] > start_east[i] + 0.02


def _assert_failsafe_timely(fleet: Fleet) -> None:
    for i, vehicle in enumerate(fleet.vehicles):
        commander = vehicle.commander
        loss_t = commander.params["COM_OF_LOSS_T"]
        failsafe = [t for t, text in commander.events if text.startswith("Failsafe activated")]
        assert failsafe, f"vehicle {i + 1} never failed safe"
        delay_s = (failsafe[0] - commander.last_setpoint_us) / 1e6
        assert loss_t + 0.04 <= delay_s <= loss_t + 0.14 + MAVSDK_STREAM_PERIOD_S * SPEED, delay_s
        assert fleet.truth(i).mode.name == "RTL"  # COM_OBL_RC_ACT = 0 (Position) without RC: Return


async def _land_and_disarm(fleet: Fleet | None, systems: list) -> None:
    for system in systems:
        await ActionAsync(system).land()
    for i, system in enumerate(systems):
        telemetry = TelemetryAsync(system)
        await _first(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND,
                     timeout_s=30)
        # PX4 disarms itself once landed; MAVSDK's disarm is refused then, which is fine
        await _first(telemetry.subscribe_armed(), lambda armed: not armed, timeout_s=15)
        if fleet is not None:
            truth = fleet.truth(i)
            assert not truth.armed and truth.landed and truth.pos_ned_m[2] == 0.0


async def _mock_scenario() -> None:
    config = fleet_config(N, ClockConfig(speed=SPEED), prearm_delay_s=4.0)
    async with Fleet(config) as fleet:
        port0 = config.network.api_remote_base_port
        mavsdk, systems = await _connect(port0)
        try:
            await _take_off_and_go_offboard(fleet, systems)
        finally:
            mavsdk.destroy()  # the offboard stream stops here
        loss_t = fleet.vehicles[0].commander.params["COM_OF_LOSS_T"]
        await fleet.wait_sim_time(fleet.sim_time_s + loss_t + 0.5)
        _assert_failsafe_timely(fleet)
        mavsdk, systems = await _connect(port0)
        try:
            await _land_and_disarm(fleet, systems)
        finally:
            mavsdk.destroy()
        assert all(math.isfinite(c) for c in fleet.truth(0).pos_ned_m)


async def _px4_scenario(px4_sih_dir: Path, work: Path, n: int = 1) -> None:
    """One PX4 per Mavsdk instance: with three behind one instance, MAVSDK 4.1 engages OFFBOARD
    on PX4 SIH but the first vehicle does not follow its attitude setpoint (docs/px4-sih.md)."""
    plan = tuple(AircraftPlan(f"v{i}", i + 1, (0.0, 4.0 * i, -3.0), (0.0, 4.0 * i, 0.0)) for i in range(n))
    port0 = free_port_run(n)
    px4 = Px4SihFleet(px4_sih_dir, plan, SIH_DEFAULT_LOCATION, load_mission("triangle").vehicle, work, port0,
                      free_port_run(n), qgc_link=False)  # fmt: skip
    async with px4:
        mavsdk, systems = await _connect(port0, n)
        try:
            await _take_off_and_go_offboard(None, systems)
        finally:
            mavsdk.destroy()  # the offboard stream stops here
        await asyncio.sleep(1.5)  # COM_OF_LOSS_T and PX4's failsafe cycle
        mavsdk, systems = await _connect(port0, n)
        try:
            for system in systems:  # PX4 without RC: offboard loss -> Return
                mode = await _first(TelemetryAsync(system).subscribe_flight_mode())
                assert mode in (FlightMode.RETURN_TO_LAUNCH, FlightMode.LAND), mode
            await _land_and_disarm(None, systems)
        finally:
            mavsdk.destroy()


@pytest.mark.timeout(90)
def test_mavsdk_flies_three_vehicles_of_the_mock() -> None:
    asyncio.run(asyncio.wait_for(_mock_scenario(), 80))


@pytest.mark.timeout(150)
def test_mavsdk_flies_a_px4_sih_vehicle_the_same_way(px4_sih_dir, tmp_path) -> None:
    asyncio.run(asyncio.wait_for(_px4_scenario(px4_sih_dir, tmp_path), 140))


async def _params_scenario() -> None:
    config = fleet_config(1)
    async with Fleet(config) as fleet:
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await mavsdk.add_any_connection(
                f"udpin://127.0.0.1:{config.network.api_remote_base_port}")
            system = await mavsdk.first_autopilot(timeout_s=10)
            assert system is not None
            param = ParamAsync(system)
            assert await param.get_param_float("COM_OF_LOSS_T") == 1.0
            assert await param.get_param_int("COM_OBL_RC_ACT") == 0
            await param.set_param_int("COM_OBL_RC_ACT", 4)
            await param.set_param_float("COM_OF_LOSS_T", 0.75)
            await ActionAsync(system).set_takeoff_altitude(4.0)  # MIS_TAKEOFF_ALT
            everything = await param.get_all_params()
        finally:
            mavsdk.destroy()
        params = fleet.vehicles[0].params
        assert (params["COM_OBL_RC_ACT"], params["COM_OF_LOSS_T"]) == (4, 0.75)
        assert params["MIS_TAKEOFF_ALT"] == 4.0
        names = {p.name for p in everything.int_params} | {p.name for p in everything.float_params}
        assert len(names) == len(params) and "MAV_SYS_ID" in names


@pytest.mark.timeout(30)
def test_mavsdk_param_plugin_reads_and_sets_px4_encoded_parameters() -> None:
    asyncio.run(asyncio.wait_for(_params_scenario(), 25))
