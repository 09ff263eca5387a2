import pytest
from fake_autopilot import FAKE_SITE, FakeAutopilot

from flightmath.geodesy import FrameTransform, GeoPoint, MapProjection
from gcs.clock import SimClock
from gcs.mavlink._dialect import mav
from gcs.mavlink.codec import Decoder
from gcs.vehicle.config import VehicleConfig
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.state_machine import Vehicle
from gcs.vehicle.telemetry import HANDLERS, TelemetryTracker


def frames_from(ap: FakeAutopilot, dt_s=0.02):
    return Decoder().decode(b"".join(ap.period(dt_s)))


def test_telemetry_is_converted_with_vehicle_time_and_clock_heartbeat_time():
    ap = FakeAutopilot(sysid=4, spawn_ned_m=(1.0, -2.0, -0.5))
    ap.receive(
        mav.MAVLink_command_long_message(4, 1, 511, 0, 49, 1e6, 0, 0, 0, 0, 0).pack(
            mav.MAVLink(None, 255, 190)
        )
    )
    tracker = TelemetryTracker(4, VehicleFrame("v", SiteReference(site=FAKE_SITE)))
    for f in frames_from(ap):
        tracker.apply(f.msg_type, f.msg, now_s=123.0)
    tel = tracker.telemetry
    # reported in its own frame, 0.6 m south... of its origin; in the mission frame where it is
    assert tel.pos_ned_m == pytest.approx((1.0, -2.0, -0.5), abs=1e-5)
    assert tel.origin_lat_lon_alt == pytest.approx((ap.origin.lat_deg, ap.origin.lon_deg, ap.origin.alt_m))
    assert tel.home_ned_m == pytest.approx((1.0, -2.0, -0.5), abs=1e-5) and tel.height_above_home_m == 0.0
    assert tel.vel_ned_m_s == (0.0, 0.0, 0.0) and tel.speed_m_s == 0.0
    assert tel.q_wxyz == (1.0, 0.0, 0.0, 0.0)
    assert tel.time_s == tel.pos_time_s == tel.att_time_s == pytest.approx(0.02)
    assert tel.last_heartbeat_s == 123.0 and tel.heartbeats == 1
    assert (tel.armed, tel.px4_main_mode, tel.px4_sub_mode) == (False, 4, 3)
    assert tel.landed_state == 2  # spawned 0.5 m up: in air
    assert tracker.unhandled == {}


def test_positions_wait_for_the_origin_and_follow_its_resets():
    ap = FakeAutopilot(sysid=1, spawn_ned_m=(3.0, 4.0, 0.0))
    tracker = TelemetryTracker(1, VehicleFrame("v", SiteReference(site=FAKE_SITE)))
    for f in frames_from(ap):
        tracker.apply(f.msg_type, f.msg, 0.0)
    assert tracker.telemetry.pos_ned_m is None and tracker.telemetry.pos_time_s is not None
    ap._origin_due = True
    for f in frames_from(ap):
        tracker.apply(f.msg_type, f.msg, 0.0)
    assert tracker.telemetry.pos_ned_m == pytest.approx((3.0, 4.0, 0.0), abs=1e-5)
    # the vehicle moves its origin 20 m east: local positions jump, the mission frame does not
    ap.origin = GeoPoint.from_mavlink(*MapProjection(ap.origin).reproject((0.0, 20.0, 0.0)).to_mavlink())
    ap.to_local = FrameTransform.between(FAKE_SITE, ap.origin)
    ap._origin_due = True
    for f in frames_from(ap):
        tracker.apply(f.msg_type, f.msg, 0.0)
    assert tracker.telemetry.pos_ned_m == pytest.approx((3.0, 4.0, 0.0), abs=1e-6)


def test_pre_arm_state_and_the_failing_check_are_kept():
    tracker = TelemetryTracker(1)
    present = mav.MAV_SYS_STATUS_PREARM_CHECK
    status = mav.MAVLink_sys_status_message(present, present, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    text = mav.MAVLink_statustext_message(4, b"Preflight Fail: heading estimate not stable")
    tracker.apply("SYS_STATUS", status, 0.0)
    tracker.apply("STATUSTEXT", text, 0.0)
    tel = tracker.telemetry
    assert tel.prearm_ok is False and tel.preflight_text == "Preflight Fail: heading estimate not stable"
    status.onboard_control_sensors_health = present
    assert tracker.apply("SYS_STATUS", status, 0.0).prearm_ok is True


def test_px4s_pre_arm_bit_in_health_only_reads_unknown_then_passed():
    # PX4 SIH (measured): MAV_SYS_STATUS_PREARM_CHECK never in present, in health once passed
    tracker = TelemetryTracker(1)
    prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
    status = mav.MAVLink_sys_status_message(0, 0, 0, 0, 16200, -1, 87, 0, 0, 0, 0, 0, 0)
    tel = tracker.apply("SYS_STATUS", status, 0.0)
    assert tel.prearm_ok is None and tel.battery_remaining == pytest.approx(0.87)
    status.onboard_control_sensors_health = prearm
    assert tracker.apply("SYS_STATUS", status, 0.0).prearm_ok is True


def test_armed_and_offboard_from_heartbeat():
    ap = FakeAutopilot(sysid=1)
    ap.armed, ap.main_mode, ap.sub_mode = True, 6, 0
    tracker = TelemetryTracker(1)
    for f in frames_from(ap):
        tracker.apply(f.msg_type, f.msg, 0.0)
    assert tracker.telemetry.armed and tracker.telemetry.px4_main_mode == 6


def test_known_ignored_types_are_no_ops_and_unknown_ones_are_counted():
    tracker = TelemetryTracker(1)
    before = tracker.telemetry
    assert tracker.apply("VFR_HUD", object(), 1.0) is before
    assert tracker.apply("UNKNOWN_9999", object(), 1.0) is before
    tracker.apply("UNKNOWN_9999", object(), 1.0)
    assert tracker.unhandled == {"UNKNOWN_9999": 2}
    assert "COMMAND_ACK" in HANDLERS and "TIMESYNC" in HANDLERS


def test_realtime_answers_timesync_at_once_and_lockstep_defers():
    request = Decoder().decode(bytes(mav.MAVLink_timesync_message(0, 777).pack(mav.MAVLink(None, 1, 1))))[0]
    clock = SimClock(start_s=2.5)
    realtime = Vehicle(VehicleConfig("rt", (0, 0, -1), sysid=1), clock)
    (reply,) = realtime.on_message(request)
    (answer,) = Decoder().decode(reply)
    assert (answer.msg.tc1, answer.msg.ts1) == (2_500_000_000, 777)
    assert realtime.pending_period_s is None

    lockstep = Vehicle(VehicleConfig("ls", (0, 0, -1), sysid=1, lockstep=True), clock)
    assert lockstep.on_message(request) == []
    assert lockstep.pending_period_s == pytest.approx(777e-9)
    (answer,) = Decoder().decode(lockstep.take_period_response())
    assert (answer.msg.tc1, answer.msg.ts1) == (2_500_000_000, 777)
    assert lockstep.pending_period_s is None and lockstep.take_period_response() is None
    # the same period again (PX4's 10 Hz TIMESYNC stream coinciding with it) is no new period
    assert lockstep.on_message(request) == [] and lockstep.pending_period_s is None


def test_frames_from_other_systems_or_components_are_ignored():
    vehicle = Vehicle(VehicleConfig("v", (0, 0, -1), sysid=1), SimClock())
    for f in frames_from(FakeAutopilot(sysid=2)):
        vehicle.on_message(f)
    assert vehicle.telemetry.heartbeats == 0


def test_the_per_frame_copy_is_dataclasses_replace():
    import dataclasses

    from gcs.vehicle.telemetry import VehicleTelemetry, _with

    tel = VehicleTelemetry(sysid=3, armed=True, heartbeats=7)
    changes = {"pos_ned_m": (1.0, 2.0, 3.0), "time_s": 4.0, "armed": False}
    assert _with(tel, **changes) == dataclasses.replace(tel, **changes)
    assert tel.pos_ned_m is None  # the original is untouched


def _placed_tracker() -> TelemetryTracker:
    """A tracker whose own EKF origin is the mission's site, so positions read back as sent."""
    tracker = TelemetryTracker(1)
    origin = mav.MAVLink_gps_global_origin_message(473977420, 85455940, 488000)
    tracker.apply("GPS_GLOBAL_ORIGIN", origin, 0.0)
    return tracker


def _position(t_ms: int, north_m: float):
    return mav.MAVLink_local_position_ned_message(t_ms, north_m, 0.0, -1.0, 1.0, 0.0, 0.0)


def test_a_position_older_than_the_newest_is_not_applied():
    tracker = _placed_tracker()
    tracker.apply("LOCAL_POSITION_NED", _position(1020, 2.0), 0.0)
    tel = tracker.apply("LOCAL_POSITION_NED", _position(1000, 1.0), 0.0)  # sent first, arrived late
    assert tel.pos_ned_m == pytest.approx((2.0, 0.0, -1.0), abs=1e-6)
    assert tel.pos_time_s == tel.time_s == 1.02
    assert tracker.freshness.stale == 1
    tel = tracker.apply("LOCAL_POSITION_NED", _position(1020, 2.0), 0.0)  # a duplicate
    assert tracker.freshness.stale == 2
    assert tracker.apply("LOCAL_POSITION_NED", _position(1040, 3.0), 0.0).pos_ned_m[0] == pytest.approx(3.0)


def test_a_late_attitude_is_dropped_and_does_not_hold_back_positions():
    tracker = _placed_tracker()
    q = mav.MAVLink_attitude_quaternion_message
    tracker.apply("ATTITUDE_QUATERNION", q(2000, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0)
    tel = tracker.apply("ATTITUDE_QUATERNION", q(1900, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0)
    assert tel.q_wxyz == (1.0, 0.0, 0.0, 0.0) and tel.att_time_s == 2.0
    tel = tracker.apply("LOCAL_POSITION_NED", _position(1950, 1.0), 0.0)  # older, but of its own kind
    assert tel.pos_time_s == 1.95 and tel.time_s == 2.0


def test_a_reboot_restarts_the_stamps():
    tracker = _placed_tracker()
    tracker.apply("LOCAL_POSITION_NED", _position(60_000, 2.0), 10.0)
    tel = tracker.apply("LOCAL_POSITION_NED", _position(1_500, 5.0), 13.0)  # 3 s silent, booted again
    assert tel.pos_ned_m[0] == pytest.approx(5.0) and tel.pos_time_s == tel.time_s == 1.5
    assert (tracker.freshness.reboots, tracker.freshness.stale) == (1, 0)


def test_the_vehicle_counts_its_stale_samples():
    ap = FakeAutopilot(sysid=1)
    vehicle = Vehicle(VehicleConfig("v", (0, 0, -1), sysid=1), SimClock())
    first, second = frames_from(ap), frames_from(ap)
    for f in second + second + first:  # a period repeated, then the one before it late
        vehicle.on_message(f)
    assert vehicle.telemetry.pos_time_s == pytest.approx(0.04)
    assert vehicle.stale_samples == 4  # position and attitude of each of the two
