"""MAVLink numbers the vehicle layer needs, re-exported so that it never imports pymavlink.

Dialect: `common` (pymavlink.dialects.v20.common). Everything we send or interpret is in
common; PX4's extra messages decode as `UNKNOWN_<id>` frames that are counted and ignored
(pymavlink cannot CRC-check them without their CRC_EXTRA, and we do not read them). `all`
would only widen the namespace with other autopilots' messages we never handle.
"""

from __future__ import annotations

from gcs.mavlink._dialect import mav

MAV_CMD_COMPONENT_ARM_DISARM = mav.MAV_CMD_COMPONENT_ARM_DISARM  # 400
MAV_CMD_DO_SET_MODE = mav.MAV_CMD_DO_SET_MODE  # 176
MAV_CMD_NAV_TAKEOFF = mav.MAV_CMD_NAV_TAKEOFF  # 22
MAV_CMD_NAV_LAND = mav.MAV_CMD_NAV_LAND  # 21
MAV_CMD_SET_MESSAGE_INTERVAL = mav.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
MAV_CMD_REQUEST_MESSAGE = mav.MAV_CMD_REQUEST_MESSAGE  # 512

MAV_RESULT_ACCEPTED = mav.MAV_RESULT_ACCEPTED
MAV_RESULT_IN_PROGRESS = mav.MAV_RESULT_IN_PROGRESS
MAV_RESULT_TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
MAV_RESULT_DENIED = mav.MAV_RESULT_DENIED
MAV_RESULT_FAILED = mav.MAV_RESULT_FAILED
MAV_RESULT_NAMES: dict[int, str] = {
    value: entry.name for value, entry in mav.enums["MAV_RESULT"].items() if value < 100
}
COMMAND_NAMES: dict[int, str] = {
    value: entry.name for value, entry in mav.enums["MAV_CMD"].items() if entry.name
}

MSG_ID_ATTITUDE = mav.MAVLINK_MSG_ID_ATTITUDE  # 30
MSG_ID_GLOBAL_POSITION_INT = mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT  # 33
MSG_ID_ATTITUDE_QUATERNION = mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION  # 31
MSG_ID_LOCAL_POSITION_NED = mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED  # 32
MSG_ID_EXTENDED_SYS_STATE = mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE  # 245
MSG_ID_TIMESYNC = mav.MAVLINK_MSG_ID_TIMESYNC  # 111
MSG_ID_GPS_GLOBAL_ORIGIN = mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN  # 49
MSG_ID_HOME_POSITION = mav.MAVLINK_MSG_ID_HOME_POSITION  # 242
MSG_ID_HEARTBEAT = mav.MAVLINK_MSG_ID_HEARTBEAT  # 0

# PX4's onboard-link default streams that nothing in gcs reads.
PX4_STREAMS_NOT_READ: tuple[int, ...] = tuple(
    getattr(mav, f"MAVLINK_MSG_ID_{name}")
    for name in (
        "ATTITUDE", "GLOBAL_POSITION_INT", "HIGHRES_IMU", "ODOMETRY", "ALTITUDE", "ATTITUDE_TARGET",
        "DISTANCE_SENSOR", "POSITION_TARGET_LOCAL_NED", "SERVO_OUTPUT_RAW", "VFR_HUD", "GPS_RAW_INT",
    )
)  # fmt: skip

MAV_SYS_STATUS_PREARM_CHECK = mav.MAV_SYS_STATUS_PREARM_CHECK

MAV_MODE_FLAG_SAFETY_ARMED = mav.MAV_MODE_FLAG_SAFETY_ARMED  # 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED  # 1
MAV_AUTOPILOT_INVALID = mav.MAV_AUTOPILOT_INVALID  # 8: a GCS or companion, not a vehicle
MAV_COMP_ID_AUTOPILOT1 = mav.MAV_COMP_ID_AUTOPILOT1  # 1

MAV_LANDED_STATE_UNDEFINED = mav.MAV_LANDED_STATE_UNDEFINED  # 0
MAV_LANDED_STATE_ON_GROUND = mav.MAV_LANDED_STATE_ON_GROUND  # 1
MAV_LANDED_STATE_IN_AIR = mav.MAV_LANDED_STATE_IN_AIR  # 2

# PX4 custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h).
PX4_MAIN_MODE_POSCTL = 3
PX4_MAIN_MODE_AUTO = 4
PX4_MAIN_MODE_OFFBOARD = 6
PX4_AUTO_SUB_MODE_TAKEOFF = 2
PX4_AUTO_SUB_MODE_LOITER = 3
PX4_AUTO_SUB_MODE_RTL = 5
PX4_AUTO_SUB_MODE_LAND = 6


def px4_modes(custom_mode: int) -> tuple[int, int]:
    """(main_mode, sub_mode) from a PX4 HEARTBEAT custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
