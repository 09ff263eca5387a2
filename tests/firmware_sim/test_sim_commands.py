"""pymavlink client tests of every command the mock autopilot implements, over real UDP."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator

import pytest
from sim_mav_client import NAN, Client, mavlink
from sim_testkit import FleetThread, fleet_and_client, fleet_config

from firmware_sim.config import ClockConfig

M = mavlink
SPEED = 4.0
ACCEPTED, DENIED, UNSUPPORTED = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED, M.MAV_RESULT_UNSUPPORTED
REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED  # PX4's answer to an arm its checks refuse
pytestmark = pytest.mark.timeout(60)


def px4_mode(main: int, sub: int = 0) -> int:
    """PX4's HEARTBEAT custom_mode: main mode in byte 2, sub mode in byte 3."""
    return main << 16 | sub << 24


LOITER, TAKEOFF, LAND, RTL = px4_mode(4, 3), px4_mode(4, 2), px4_mode(4, 6), px4_mode(4, 5)
POSCTL, OFFBOARD = px4_mode(3), px4_mode(6)


@pytest.fixture
def sim(request: pytest.FixtureRequest) -> Iterator[tuple[FleetThread, Client]]:
    overrides = getattr(request, "param", {})
    with fleet_and_client(fleet_config(1, ClockConfig(speed=SPEED), **overrides), 0) as pair:
        yield pair


class Streamer:
    """Sends a setpoint every 50 ms of wall time from a thread, like an offboard client."""

    def __init__(self, send: Callable[[], None]):
        self._send, self._stop = send, threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            self._send()

    def __enter__(self) -> Streamer:
        self._send()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2)


def _take_off(fleet: FleetThread, client: Client, alt_m: float | None = None) -> None:
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    amsl = NAN if alt_m is None else fleet.config.home.alt_m + alt_m
    assert client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, amsl) == ACCEPTED
    client.wait_mode(TAKEOFF, timeout_s=2)  # announced at once, as PX4 does
    client.wait_mode(LOITER, timeout_s=20)  # PX4 SIH: ~4 s on the ground first, then the climb


def test_heartbeat_is_px4_quadrotor_in_hold(sim) -> None:
    _, client = sim
    hb = client.heartbeat()
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == LOITER and hb.get_srcComponent() == 1


def test_arm_and_disarm(sim) -> None:
    fleet, client = sim
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    client.wait_armed(True)
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED
    client.wait_armed(False)
    assert not fleet.truth(0).armed


@pytest.mark.parametrize("sim", [{"prearm_ok": False}], indirect=True)
def test_prearm_failure_denies_arming_unless_forced(sim) -> None:
    _, client = sim
    sys_status = client.wait("SYS_STATUS")
    assert not sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == REJECTED
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == ACCEPTED
    client.wait_armed(True)


def test_auto_disarm_without_takeoff_follows_com_disarm_prflt(sim) -> None:
    fleet, client = sim
    client.set_param("COM_DISARM_PRFLT", 1.5)
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    client.wait_armed(False, timeout_s=15)
    events = dict((text, t_us) for t_us, text in fleet.fleet.vehicles[0].commander.events)
    held_s = (events["Disarmed (no takeoff)"] - events["Armed"]) / 1e6
    assert 1.5 <= held_s <= 1.5 + 0.02  # one control tick


def test_takeoff_hold_and_land(sim) -> None:
    fleet, client = sim
    _take_off(fleet, client, alt_m=4.0)
    fleet.wait_sim(2.0)
    down = fleet.truth(0).pos_ned_m[2]
    assert down == pytest.approx(-4.0, abs=0.5)  # PX4 SIH ends its take-off ~0.4 m short
    client.drain()
    state = client.wait("EXTENDED_SYS_STATE")
    assert state.landed_state == M.MAV_LANDED_STATE_IN_AIR
    assert client.command(M.MAV_CMD_NAV_LAND) == ACCEPTED
    client.wait_mode(LAND)
    client.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND,
                timeout_s=15)
    client.wait_armed(False, timeout_s=15)  # COM_DISARM_LAND
    assert fleet.truth(0).pos_ned_m[2] == 0.0


def test_reposition_then_return_to_launch(sim) -> None:
    fleet, client = sim
    _take_off(fleet, client)
    home = client.wait("HOME_POSITION", timeout_s=15)
    lat, lon = home.latitude + 100, home.longitude  # about 1.1 m north
    client.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, NAN, lat, lon, 3.0)
    assert client.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION).result == 0
    fleet.wait_sim(5.0)
    north, _, down = fleet.truth(0).pos_ned_m
    assert north == pytest.approx(1.11, abs=0.2) and down == pytest.approx(-3.0, abs=0.3)
    client.set_param("RTL_RETURN_ALT", 5.0)
    assert client.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ACCEPTED
    client.wait_mode(RTL)
    client.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 4700, timeout_s=10)
    client.wait_armed(False, timeout_s=30)
    north, east, down = fleet.truth(0).pos_ned_m
    assert math.hypot(north, east) < 1.0 and down == 0.0


def test_mode_switching_rules(sim) -> None:
    fleet, client = sim
    assert client.set_mode(3) == ACCEPTED  # POSCTL
    client.wait_mode(POSCTL)
    assert client.set_mode(1) == DENIED  # MANUAL needs RC
    assert client.set_mode(6) == DENIED  # OFFBOARD without a setpoint stream
    client.send_position_target(0.0, 0.0, -2.0)
    fleet.wait_sim(0.7)
    assert client.set_mode(6) == DENIED  # the stream has been silent for > 0.5 s (< 2 Hz)
    assert client.set_mode(4, 3) == ACCEPTED
    client.wait_mode(LOITER)
    assert client.set_mode(42) == UNSUPPORTED


def test_offboard_position_setpoints_and_loss_failsafe(sim) -> None:
    fleet, client = sim
    _take_off(fleet, client)
    with Streamer(lambda: client.send_position_target(2.0, -1.0, -3.0)):
        fleet.wait_sim(0.5)
        assert client.set_mode(6) == ACCEPTED
        client.wait_mode(OFFBOARD)
        fleet.wait_sim(8.0)
        truth = fleet.truth(0)
        target = fleet.fleet.vehicles[0].frame.to_world.position((2.0, -1.0, -3.0))  # its EKF frame
        assert truth.pos_ned_m == pytest.approx(target, abs=0.2)
    client.wait_mode(RTL, timeout_s=15)  # COM_OBL_RC_ACT 0, Position, without RC: Return (PX4 SIH)
    commander = fleet.fleet.vehicles[0].commander
    failsafe_us = next(t for t, text in commander.events if text.startswith("Failsafe activated"))
    assert 1.04 <= (failsafe_us - commander.last_setpoint_us) / 1e6 <= 1.14  # PX4 SIH: 1.04-1.14 s


def test_an_offboard_position_step_down_descends_at_px4s_limit(sim) -> None:
    """PX4's position controller limits OFFBOARD's vertical speed as every mode's (mc_pos_control:
    MPC_Z_VEL_MAX_DN, 1.5 m/s); the mock once came down a 14 m step at up to 7 m/s."""
    fleet, client = sim
    _take_off(fleet, client, alt_m=12.0)
    with Streamer(lambda: client.send_position_target(0.0, 0.0, -2.0)):
        fleet.wait_sim(0.5)
        assert client.set_mode(6) == ACCEPTED
        client.wait_mode(OFFBOARD)
        fleet.wait_sim(2.5)
        down_m_s = []
        for _ in range(8):
            fleet.wait_sim(0.25)
            down_m_s.append(fleet.truth(0).vel_ned_m_s[2])
    assert max(down_m_s) == pytest.approx(1.5, abs=0.15), down_m_s


@pytest.mark.parametrize(
    ("action", "mode", "armed"),
    [(1, RTL, True), (3, RTL, True), (4, LAND, True), (5, LOITER, True),
     (6, OFFBOARD, False), (7, OFFBOARD, False)],
)
def test_offboard_loss_action_follows_com_obl_rc_act(sim, action: int, mode: int,
                                                       armed: bool) -> None:
    fleet, client = sim
    client.set_param_int("COM_OBL_RC_ACT", action)
    _take_off(fleet, client)
    with Streamer(lambda: client.send_position_target(0.0, 0.0, -2.5)):
        fleet.wait_sim(0.5)
        assert client.set_mode(6) == ACCEPTED
        client.wait_mode(OFFBOARD)
    flag = M.MAV_MODE_FLAG_SAFETY_ARMED
    client.heartbeat(lambda m: m.custom_mode == mode and bool(m.base_mode & flag) == armed, 5)
    assert fleet.truth(0).armed == armed



def test_offboard_velocity_setpoints(sim) -> None:
    fleet, client = sim
    _take_off(fleet, client)

    def send_velocity() -> None:
        client.mav.set_position_target_local_ned_send(
            time_boot_ms=0, target_system=1, target_component=1,
            coordinate_frame=M.MAV_FRAME_LOCAL_NED, type_mask=0b0000_1111_1100_0111,
            x=0, y=0, z=0, vx=1.0, vy=0.0, vz=-0.2, afx=0, afy=0, afz=0, yaw=0, yaw_rate=0,
        )

    with Streamer(send_velocity):
        fleet.wait_sim(0.3)
        assert client.set_mode(6) == ACCEPTED
        fleet.wait_sim(4.0)
        truth = fleet.truth(0)
    assert truth.vel_ned_m_s == pytest.approx((1.0, 0.0, -0.2), abs=0.1)


def test_attitude_target_type_mask_rates_only(sim) -> None:
    fleet, client = sim
    _take_off(fleet, client)
    rates_only = 0b1000_0011  # ignore attitude, roll and pitch rate: yaw rate and thrust apply

    def send_yaw_rate() -> None:
        client.mav.set_attitude_target_send(
            time_boot_ms=0, target_system=1, target_component=1, type_mask=rates_only,
            q=[1, 0, 0, 0], body_roll_rate=0, body_pitch_rate=0, body_yaw_rate=0.5, thrust=0.5,
        )

    with Streamer(send_yaw_rate):
        fleet.wait_sim(0.3)
        assert client.set_mode(6) == ACCEPTED
        client.drain()
        first = client.wait("ATTITUDE")
        fleet.wait_sim(1.0)
        client.drain()
        second = client.wait("ATTITUDE")
    dt_s = (second.time_boot_ms - first.time_boot_ms) / 1000
    assert second.yawspeed == pytest.approx(0.5, abs=0.02)
    assert (second.yaw - first.yaw) / dt_s == pytest.approx(0.5, abs=0.05)


def test_home_termination_and_capability_commands(sim) -> None:
    fleet, client = sim
    assert client.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == ACCEPTED
    assert client.wait("AUTOPILOT_VERSION").capabilities & M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    home = fleet.config.home
    lat, lon = home.lat_deg + 1e-4, home.lon_deg  # 11.1 m north of the origin
    # COMMAND_INT: COMMAND_LONG's float32 degrees would be off by decimetres.
    client.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0,
                                0, round(lat * 1e7), round(lon * 1e7), home.alt_m)
    ack = client.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_SET_HOME)
    assert ack.result == ACCEPTED
    assert client.command(M.MAV_CMD_GET_HOME_POSITION) == ACCEPTED
    position = client.wait("HOME_POSITION")
    to_local = fleet.fleet.vehicles[0].frame.to_local  # HOME_POSITION x, y, z: its own EKF frame
    expected = to_local.position((11.12, 0.0, 0.0))
    assert (position.x, position.y, position.z) == pytest.approx(expected, abs=0.01)
    assert client.command(M.MAV_CMD_DO_SET_HOME, 1) == ACCEPTED  # back to where it stands
    client.command(M.MAV_CMD_GET_HOME_POSITION)
    here = client.wait("LOCAL_POSITION_NED")
    assert client.wait("HOME_POSITION").x == pytest.approx(here.x, abs=1e-6)
    _take_off(fleet, client)
    assert client.command(M.MAV_CMD_DO_FLIGHTTERMINATION, 1) == ACCEPTED
    client.wait_armed(False)
    fleet.wait_sim(2.0)
    # motors off: it fell. Within 0.1 mm: the fleet runs on its own thread and this read can fall
    # between a step's integration (a resting vehicle sinks g·dt² = 61 µm) and its ground clamp
    assert fleet.truth(0).pos_ned_m[2] == pytest.approx(0.0, abs=1e-4)


@pytest.mark.parametrize("sim", [{"prearm_delay_s": 5.0}], indirect=True)
def test_pre_arm_passes_seconds_after_boot_as_on_px4(sim) -> None:
    """PX4 SIH: "Preflight Fail: heading estimate not stable" first, pre-arm OK 4-6 s in."""
    fleet, client = sim
    text = client.wait("STATUSTEXT", lambda m: m.text.startswith("Preflight Fail"), timeout_s=15)
    assert "heading estimate not stable" in text.text
    status = client.wait("SYS_STATUS")
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert fleet.sim_time_s() < 5.0
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == REJECTED
    fleet.call(fleet.fleet.wait_sim_time(5.0))
    client.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED


def test_after_a_failsafe_landing_it_shows_offboard_and_arms_only_after_a_mode_change(sim) -> None:
    """PX4 SIH: offboard loss -> AUTO_RTL, lands, auto-disarms, then reports its intended mode
    (OFFBOARD) again, and refuses to arm until another mode is set."""
    fleet, client = sim
    client.set_param("RTL_RETURN_ALT", 3.0)
    _take_off(fleet, client, 2.0)
    with Streamer(lambda: client.send_position_target(0.0, 0.0, -2.0)):
        fleet.wait_sim(0.5)
        assert client.set_mode(6) == ACCEPTED
        client.wait_mode(OFFBOARD)
    client.wait_mode(RTL, timeout_s=15)
    client.wait_armed(False, timeout_s=30)
    client.wait_mode(OFFBOARD)
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == REJECTED
    assert client.set_mode(4, 3) == ACCEPTED  # AUTO_LOITER
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
