"""Telemetry messages built from a VehicleSnapshot: pure functions, time comes in the snapshot.

Values go out as the wire types (float32, scaled integers), which is the discretisation a real
link has. BUILDERS maps message id -> builder; it is also what REQUEST_MESSAGE can ask for.
WIRE_FIELDS holds the hot streams' field values, BUILDERS wraps them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from firmware_sim.mavlink import codec
from firmware_sim.mavlink.snapshot import VehicleSnapshot
from firmware_sim.mavlink.telemetry_extra import EXTRA_BUILDERS
from flightmath.geodesy import MapProjection

# Simulated wall-clock epoch (2026-01-01T00:00:00Z) so SYSTEM_TIME is deterministic too.
SIM_EPOCH_UNIX_US = 1_767_225_600_000_000
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK
AUTOPILOT_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
)
PX4_VERSION = 0x010F0400 | 255  # v1.15.4, release


# The hot streams (and HEARTBEAT) build their field values in wire order (arrays flat), which the
# codec frames without a pymavlink message (codec.encode_fields); their BUILDERS entries wrap the
# same values in a message (codec.message_of), so both paths send the same bytes.
Fields = tuple[Any, ...]


def heartbeat_fields(s: VehicleSnapshot) -> Fields:
    base = s.mode.base_mode_flags | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if s.armed else 0)
    status = mavlink.MAV_STATE_ACTIVE if s.armed else mavlink.MAV_STATE_STANDBY
    # custom_mode, type, autopilot, base_mode, system_status, mavlink_version
    return s.mode.custom_mode, mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, status, 3


def attitude_fields(s: VehicleSnapshot) -> Fields:
    return s.time_boot_ms, *s.euler_rad, *s.rate_body_rad_s


def attitude_quaternion_fields(s: VehicleSnapshot) -> Fields:
    return s.time_boot_ms, *s.q_body_to_ned, *s.rate_body_rad_s, 0.0, 0.0, 0.0, 0.0  # repr_offset_q


def local_position_ned_fields(s: VehicleSnapshot) -> Fields:
    return s.time_boot_ms, *s.pos_ned_m, *s.vel_ned_m_s


def global_position_int_fields(s: VehicleSnapshot) -> Fields:
    p = MapProjection(s.origin).reproject(s.pos_ned_m)
    lat, lon, alt = p.lat_deg, p.lon_deg, p.alt_m
    home_down = (s.home_ned_m or s.pos_ned_m)[2]
    heading = math.degrees(s.euler_rad[2]) % 360.0
    vn, ve, vd = (round(v * 100) for v in s.vel_ned_m_s)
    return (s.time_boot_ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((home_down - s.pos_ned_m[2]) * 1000), vn, ve, vd, round(heading * 100) % 36000)  # fmt: skip


def timesync_request_fields(s: VehicleSnapshot) -> Fields:
    return 0, s.time_us * 1000  # tc1 = 0 (a request), ts1 = our clock in ns


WIRE_FIELDS: dict[int, Callable[[VehicleSnapshot], Fields]] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: heartbeat_fields,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: attitude_fields,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion_fields,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned_fields,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int_fields,
    mavlink.MAVLINK_MSG_ID_TIMESYNC: timesync_request_fields,
}


def sys_status(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    # PX4 SIH sets the pre-arm bit in health only, not in present or enabled (measured)
    health = SENSORS | (PREARM if s.prearm_ok else 0)
    return mavlink.MAVLink_sys_status_message(
        onboard_control_sensors_present=SENSORS,
        onboard_control_sensors_enabled=SENSORS,
        onboard_control_sensors_health=health,
        load=200,
        voltage_battery=round(1000 * s.battery_cell_v * s.battery_cells),
        current_battery=-1,
        battery_remaining=round(100 * s.battery_remaining),
        drop_rate_comm=0,
        errors_comm=0,
        errors_count1=0,
        errors_count2=0,
        errors_count3=0,
        errors_count4=0,
    )


def extended_sys_state(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_extended_sys_state_message(
        vtol_state=mavlink.MAV_VTOL_STATE_UNDEFINED, landed_state=int(s.landed_state)
    )


def home_position(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    home = s.home_ned_m or s.pos_ned_m
    lat_e7, lon_e7, alt_mm = MapProjection(s.origin).reproject(home).to_mavlink()
    return mavlink.MAVLink_home_position_message(
        latitude=lat_e7,
        longitude=lon_e7,
        altitude=alt_mm,
        x=home[0],
        y=home[1],
        z=home[2],
        q=[1.0, 0.0, 0.0, 0.0],
        approach_x=0.0,
        approach_y=0.0,
        approach_z=0.0,
        time_usec=s.time_us,
    )


def gps_global_origin(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    """The EKF origin of LOCAL_POSITION_NED; streamed, PX4 sends it only when it changed."""
    lat_e7, lon_e7, alt_mm = s.origin.to_mavlink()
    return mavlink.MAVLink_gps_global_origin_message(lat_e7, lon_e7, alt_mm, s.origin_set_us)


def odometry(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    nan21 = [math.nan] + [0.0] * 20
    return mavlink.MAVLink_odometry_message(
        time_usec=s.time_us,
        frame_id=mavlink.MAV_FRAME_LOCAL_NED,
        child_frame_id=mavlink.MAV_FRAME_BODY_FRD,
        x=s.pos_ned_m[0],
        y=s.pos_ned_m[1],
        z=s.pos_ned_m[2],
        q=list(s.q_body_to_ned),
        vx=s.vel_ned_m_s[0],
        vy=s.vel_ned_m_s[1],
        vz=s.vel_ned_m_s[2],
        rollspeed=s.rate_body_rad_s[0],
        pitchspeed=s.rate_body_rad_s[1],
        yawspeed=s.rate_body_rad_s[2],
        pose_covariance=nan21,
        velocity_covariance=nan21,
        reset_counter=0,
        estimator_type=mavlink.MAV_ESTIMATOR_TYPE_NAIVE,
        quality=100,
    )


def battery_status(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    """PX4's simulated pack (firmware_sim.autopilot.battery): no current sensor, as in SITL."""
    cells = min(s.battery_cells, 10)
    return mavlink.MAVLink_battery_status_message(
        id=0,
        battery_function=mavlink.MAV_BATTERY_FUNCTION_ALL,
        type=mavlink.MAV_BATTERY_TYPE_LIPO,
        temperature=32767,
        voltages=[round(1000 * s.battery_cell_v)] * cells + [65535] * (10 - cells),
        current_battery=-1,
        current_consumed=-1,
        energy_consumed=-1,
        battery_remaining=round(100 * s.battery_remaining),
        time_remaining=0,
        charge_state=s.battery_level,
        voltages_ext=[0] * 4,
        mode=0,
        fault_bitmask=0,
    )


def system_time(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_system_time_message(SIM_EPOCH_UNIX_US + s.time_us, s.time_boot_ms)


def autopilot_version(s: VehicleSnapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_autopilot_version_message(
        capabilities=AUTOPILOT_CAPABILITIES,
        flight_sw_version=PX4_VERSION,
        middleware_sw_version=PX4_VERSION,
        os_sw_version=0,
        board_version=0,
        flight_custom_version=[0] * 8,
        middleware_custom_version=[0] * 8,
        os_custom_version=[0] * 8,
        vendor_id=0,
        product_id=0,
        uid=0x5F51_0000 + s.sysid,
    )


def _wrapped(msg_id: int, fields: Callable[[VehicleSnapshot], Fields]) -> Builder:
    return lambda s: codec.message_of(msg_id, fields(s))


Builder = Callable[[VehicleSnapshot], mavlink.MAVLink_message]
BUILDERS: dict[int, Builder] = EXTRA_BUILDERS | {
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
    mavlink.MAVLINK_MSG_ID_ODOMETRY: odometry,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: system_time,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
} | {msg_id: _wrapped(msg_id, fields) for msg_id, fields in WIRE_FIELDS.items()}
