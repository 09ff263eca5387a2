"""pymavlink client tests of the parameter protocol, streams, requests, TIMESYNC, addressing and
setpoint validation."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from sim_mav_client import NAN, Client, float_as_int, mavlink
from sim_testkit import FleetThread, fleet_and_client, fleet_config

from firmware_sim.config import ClockConfig
from flightmath import quaternion

M = mavlink
SPEED = 4.0
pytestmark = pytest.mark.timeout(60)
REQUIRED_PARAMS = {"MAV_SYS_ID", "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DISARM_PRFLT",
                   "MPC_THR_HOVER", "SIM_MASS", "SIM_DRAG"}


@pytest.fixture
def sim() -> Iterator[tuple[FleetThread, Client]]:
    with fleet_and_client(fleet_config(2, ClockConfig(speed=SPEED)), 1) as pair:
        yield pair


def test_param_request_list_read_and_set(sim) -> None:
    fleet, client = sim
    client.mav.param_request_list_send(2, 1)
    first = client.wait("PARAM_VALUE")
    values = {first.param_id: first}
    while len(values) < first.param_count:
        msg = client.wait("PARAM_VALUE")
        values[msg.param_id] = msg
    assert set(values) >= REQUIRED_PARAMS
    assert sorted(m.param_index for m in values.values()) == list(range(first.param_count))
    sys_id = values["MAV_SYS_ID"]
    assert sys_id.param_type == M.MAV_PARAM_TYPE_INT32 and float_as_int(sys_id.param_value) == 2
    assert values["SIM_MASS"].param_value == pytest.approx(0.468)

    client.mav.param_request_read_send(2, 1, b"", values["COM_OF_LOSS_T"].param_index)
    assert client.wait("PARAM_VALUE").param_id == "COM_OF_LOSS_T"
    client.mav.param_request_read_send(2, 1, b"MPC_THR_HOVER", -1)
    assert client.wait("PARAM_VALUE").param_value == pytest.approx(0.5)

    echo = client.set_param("SIM_MASS", 0.6)
    assert echo.param_value == pytest.approx(0.6)
    assert fleet.fleet.physics.params.mass_kg[1] == pytest.approx(0.6)
    assert fleet.fleet.physics.params.mass_kg[0] == pytest.approx(0.468)  # not the neighbour


def test_param_set_changes_behaviour(sim) -> None:
    fleet, client = sim
    # A weaker airframe (true hover thrust 0.6) with the controller still assuming 0.5: the
    # velocity integrator must find the new hover thrust.
    client.set_param("SIM_THR_HOVER", 0.6)
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN) == 0
    fleet.wait_sim(10.0)  # PX4 SIH: 4 s on the ground, then the climb
    thrust = fleet.fleet.vehicles[1].commander.last_thrust
    assert thrust == pytest.approx(0.6, abs=0.02)
    assert fleet.truth(1).pos_ned_m[2] == pytest.approx(-2.5, abs=0.6)  # ends ~0.45 m short


def test_unknown_param_set_is_ignored(sim) -> None:
    _, client = sim
    client.mav.param_set_send(2, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32)
    client.mav.param_request_read_send(2, 1, b"COM_OF_LOSS_T", -1)
    assert client.wait("PARAM_VALUE").param_id == "COM_OF_LOSS_T"


def _rate_hz(client: Client, msg_type: str, n: int = 40) -> float:
    client.drain()
    stamps = [client.wait(msg_type).time_boot_ms for _ in range(n)]
    return (n - 1) / ((stamps[-1] - stamps[0]) / 1000)


def test_default_stream_rates_and_set_message_interval(sim) -> None:
    _, client = sim
    for msg_type, hz in (("ATTITUDE", 100), ("ATTITUDE_QUATERNION", 50),
                         ("LOCAL_POSITION_NED", 30), ("GLOBAL_POSITION_INT", 50)):
        assert _rate_hz(client, msg_type) == pytest.approx(hz, rel=0.1), msg_type
    assert client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 50_000) == 0
    assert _rate_hz(client, "ATTITUDE", 10) == pytest.approx(20, rel=0.1)
    assert client.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE) == 0
    assert client.wait("MESSAGE_INTERVAL").interval_us == 50_000
    assert client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1) == 0
    client.drain()
    with pytest.raises(AssertionError):
        client.wait("ATTITUDE", timeout_s=0.5)
    assert client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == M.MAV_RESULT_FAILED  # as PX4 SIH
    # PX4 SIH refuses any HEARTBEAT rate, even its own 1 Hz
    for interval_us in (100_000, 1_000_000, 0):
        assert client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, interval_us) == M.MAV_RESULT_FAILED


def test_request_message_and_unknown_commands(sim) -> None:
    _, client = sim
    msg_id = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
    assert client.command(M.MAV_CMD_REQUEST_MESSAGE, msg_id) == 0
    version = client.wait("AUTOPILOT_VERSION")
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert client.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION) == 0
    client.wait("HOME_POSITION")
    assert client.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_BATTERY_STATUS) == 0
    assert client.wait("BATTERY_STATUS").battery_remaining == 100
    assert client.command(M.MAV_CMD_REQUEST_MESSAGE, 9999) == M.MAV_RESULT_UNSUPPORTED
    assert client.command(M.MAV_CMD_DO_SET_SERVO, 1, 1500) == M.MAV_RESULT_UNSUPPORTED
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, NAN, NAN) == 0  # NaN = 'not 1'


def test_timesync_and_system_time_follow_simulated_time(sim) -> None:
    fleet, client = sim
    client.mav.timesync_send(0, 123456789)
    reply = client.wait("TIMESYNC", lambda m: m.ts1 == 123456789)
    now_ns = fleet.sim_time_s() * 1e9
    assert 0 < reply.tc1 <= now_ns
    request = client.wait("TIMESYNC", lambda m: m.tc1 == 0)  # PX4's own 10 Hz requests
    assert request.ts1 <= fleet.sim_time_s() * 1e9
    system_time = client.wait("SYSTEM_TIME")
    assert system_time.time_boot_ms <= fleet.sim_time_s() * 1000


def test_messages_for_another_system_are_dropped_and_counted(sim) -> None:
    fleet, client = sim
    before = fleet.counters(1).rx_other_target
    client.mav.command_long_send(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    client.mav.command_long_send(2, 99, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    client.mav.param_request_read_send(2, 1, b"COM_OF_LOSS_T", -1)
    client.wait("PARAM_VALUE")  # both earlier datagrams have been processed by now
    assert fleet.counters(1).rx_other_target == before + 2
    assert not fleet.truth(1).armed


def test_invalid_attitude_setpoints_are_rejected_never_applied(sim) -> None:
    fleet, client = sim
    level = tuple(quaternion.from_euler(0.0, 0.0, 0.0))
    client.send_attitude_target(level, 0.0)
    bad = [
        ((NAN, 0.0, 0.0, 0.0), 0.5),  # NaN
        ((1.01, 0.0, 0.0, 0.0), 0.5),  # not unit
        (level, 1.5),  # thrust above 1
        (level, -0.1),
        (level, float("inf")),
    ]
    for q, thrust in bad:
        client.send_attitude_target(q, thrust)
    client.mav.param_request_read_send(2, 1, b"COM_OF_LOSS_T", -1)
    client.wait("PARAM_VALUE")
    counters = fleet.counters(1)
    assert (counters.setpoints_accepted, counters.setpoints_rejected) == (1, len(bad))
    assert fleet.fleet.vehicles[1].commander.setpoint.thrust == 0.0
