"""The rest of PX4's onboard-link default streams: messages ground stations and tools read and
the formation does not (it turns them off). Pure builders of a VehicleSnapshot, as in
`telemetry`; their values are plausible for a healthy vehicle, not a sensor model.

PX4's CURRENT_MODE and OPEN_DRONE_ID_* streams are not sent: CURRENT_MODE is not in pymavlink's
common dialect, and remote ID is not something a mock should claim (docs/px4-conformance.md).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from firmware_sim.mavlink.snapshot import VehicleSnapshot
from flightmath.geodesy import MapProjection

M = mavlink
GRAVITY_M_S2 = 9.81
SEA_LEVEL_HPA, HPA_PER_M = 1013.25, 0.12  # a linear atmosphere: enough for a barometer reading
# PX4 SIH's EKF2 (measured): 0xa4 at boot, 0xe5 a second later, then 0x3ff (every flag up to
# PRED_POS_HORIZ_ABS, CONST_POS_MODE included) from about when its pre-arm checks pass.
GPS_FLAGS = 0x3FF
SETTLING_FLAGS = 0xA4
# SIM_GPS_GLITCH: attitude and velocity, no absolute position, the glitch flag
GPS_LOST_FLAGS = M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_GPS_GLITCH


def _alt_amsl_m(s: VehicleSnapshot) -> float:
    return s.origin.alt_m - s.pos_ned_m[2]


def _height_above_home_m(s: VehicleSnapshot) -> float:
    return (s.home_ned_m or s.pos_ned_m)[2] - s.pos_ned_m[2]


def highres_imu(s: VehicleSnapshot) -> M.MAVLink_message:
    """Specific force at rest or in steady flight (thrust along body -z), gyro = body rates."""
    p, q, r = s.rate_body_rad_s
    thrust_acc = -s.thrust * GRAVITY_M_S2 / max(s.hover_thrust, 1e-3) if s.armed else -GRAVITY_M_S2
    pressure = SEA_LEVEL_HPA - HPA_PER_M * _alt_amsl_m(s)
    return M.MAVLink_highres_imu_message(
        s.time_us,
        0.0,
        0.0,
        thrust_acc,
        p,
        q,
        r,
        0.21,
        0.0,
        0.43,
        pressure,
        0.0,
        _alt_amsl_m(s),
        25.0,
        0x1FFF,
        0,
    )


def vfr_hud(s: VehicleSnapshot) -> M.MAVLink_message:
    vn, ve, vd = s.vel_ned_m_s
    heading = round(math.degrees(s.euler_rad[2])) % 360
    return M.MAVLink_vfr_hud_message(
        0.0, math.hypot(vn, ve), heading, round(100 * s.thrust), _alt_amsl_m(s), -vd
    )


def altitude(s: VehicleSnapshot) -> M.MAVLink_message:
    amsl = _alt_amsl_m(s)
    return M.MAVLink_altitude_message(
        s.time_us,
        amsl,
        amsl,
        -s.pos_ned_m[2],
        _height_above_home_m(s),
        math.nan,
        max(0.0, _height_above_home_m(s)),
    )


def attitude_target(s: VehicleSnapshot) -> M.MAVLink_message:
    """Its attitude and thrust command: the mock does not expose its controller's setpoint."""
    return M.MAVLink_attitude_target_message(
        s.time_boot_ms, 7, list(s.q_body_to_ned), 0.0, 0.0, 0.0, s.thrust
    )


def position_target_local_ned(s: VehicleSnapshot) -> M.MAVLink_message:
    """Where it is, as the target: the mock does not expose its controller's targets."""
    return M.MAVLink_position_target_local_ned_message(
        s.time_boot_ms, M.MAV_FRAME_LOCAL_NED, 0b0000_1100_0000_0000, *s.pos_ned_m, *s.vel_ned_m_s,
        0.0, 0.0, 0.0, s.euler_rad[2], 0.0,
    )  # fmt: skip


def servo_output_raw(s: VehicleSnapshot) -> M.MAVLink_message:
    pwm = round(1000 + 1000 * s.thrust) if s.armed else 900
    return M.MAVLink_servo_output_raw_message(s.time_us & 0xFFFFFFFF, 0, pwm, pwm, pwm, pwm, 0, 0, 0, 0)


def distance_sensor(s: VehicleSnapshot) -> M.MAVLink_message:
    """A downward rangefinder over flat ground, as SIH simulates."""
    cm = round(100 * max(0.0, _height_above_home_m(s)))
    return M.MAVLink_distance_sensor_message(
        s.time_boot_ms,
        10,
        10000,
        min(cm, 10000),
        M.MAV_DISTANCE_SENSOR_LASER,
        0,
        M.MAV_SENSOR_ROTATION_PITCH_270,
        0,
    )


def gps_raw_int(s: VehicleSnapshot) -> M.MAVLink_message:
    where = MapProjection(s.origin).reproject(s.pos_ned_m)
    lat, lon, alt = where.to_mavlink()
    vn, ve, _ = s.vel_ned_m_s
    cog = round(math.degrees(math.atan2(ve, vn)) * 100) % 36000
    return M.MAVLink_gps_raw_int_message(
        s.time_us, M.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120, round(100 * math.hypot(vn, ve)), cog, 12
    )


def estimator_status(s: VehicleSnapshot) -> M.MAVLink_message:
    flags = GPS_LOST_FLAGS if s.gps_glitch else GPS_FLAGS if s.estimator_settled else SETTLING_FLAGS
    return M.MAVLink_estimator_status_message(s.time_us, flags, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0, 0.3, 0.3)


def mission_current(s: VehicleSnapshot) -> M.MAVLink_message:
    return M.MAVLink_mission_current_message(0)


def ping(s: VehicleSnapshot) -> M.MAVLink_message:
    """PX4 pings its link once a second (a request: target 0) to measure round trips."""
    return M.MAVLink_ping_message(s.time_us, s.time_us // 1_000_000 & 0xFFFFFFFF, 0, 0)


def scaled_pressure(s: VehicleSnapshot) -> M.MAVLink_message:
    return M.MAVLink_scaled_pressure_message(
        s.time_boot_ms, SEA_LEVEL_HPA - HPA_PER_M * _alt_amsl_m(s), 0.0, 2500
    )


def vibration(s: VehicleSnapshot) -> M.MAVLink_message:
    return M.MAVLink_vibration_message(s.time_us, 0.01, 0.01, 0.01, 0, 0, 0)


EXTRA_BUILDERS = {
    M.MAVLINK_MSG_ID_HIGHRES_IMU: highres_imu,
    M.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    M.MAVLINK_MSG_ID_ALTITUDE: altitude,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: attitude_target,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: position_target_local_ned,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    M.MAVLINK_MSG_ID_DISTANCE_SENSOR: distance_sensor,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: estimator_status,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    M.MAVLINK_MSG_ID_PING: ping,
    M.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    M.MAVLINK_MSG_ID_VIBRATION: vibration,
}
