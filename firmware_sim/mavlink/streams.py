"""Message streams on simulated time, per link, changeable with SET_MESSAGE_INTERVAL.

Intervals are integers of microseconds; the next due time advances by whole intervals, so the
mean rate is exact even when the physics step does not divide the interval.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

M = mavlink
_HZ = 1_000_000
# PX4's onboard-link defaults (mavlink_main.cpp, MAVLINK_MODE_ONBOARD), as measured on PX4 SIH
# (docs/px4-conformance.md): GPS_RAW_INT at the SIH GPS's 8 Hz.
ONBOARD_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1,
    M.MAVLINK_MSG_ID_ATTITUDE: 100,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 50,
    M.MAVLINK_MSG_ID_ODOMETRY: 30,
    M.MAVLINK_MSG_ID_SYS_STATUS: 5,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5,
    M.MAVLINK_MSG_ID_TIMESYNC: 10,
    M.MAVLINK_MSG_ID_ALTITUDE: 10,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 10,
    M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 10,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 10,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10,
    M.MAVLINK_MSG_ID_VFR_HUD: 10,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 8,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1,
    M.MAVLINK_MSG_ID_PING: 1,
    M.MAVLINK_MSG_ID_SCALED_PRESSURE: 1,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_VIBRATION: 0.5,
}
# Roughly PX4's normal (GCS) mode: enough for a map and an attitude indicator.
GCS_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1,
    M.MAVLINK_MSG_ID_ATTITUDE: 20,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 5,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
}


def interval_us(rate_hz: float) -> int:
    return round(_HZ / rate_hz)


class StreamSchedule:
    def __init__(self, defaults_hz: dict[int, float], streamable: set[int]):
        self._defaults = {mid: interval_us(hz) for mid, hz in defaults_hz.items()}
        self._streamable = streamable
        self._interval: dict[int, int] = dict(self._defaults)
        self._next_us: dict[int, int] = dict.fromkeys(self._interval, 0)
        self._earliest_us = 0

    @property
    def next_due_us(self) -> int:
        return self._earliest_us

    def interval_of(self, msg_id: int) -> int:
        """Current interval in us; -1 when the stream is off (MESSAGE_INTERVAL semantics)."""
        return self._interval.get(msg_id, -1)

    def set_interval(self, msg_id: int, interval_us_: int, now_us: int) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 off, 0 default, > 0 microseconds. False: unknown."""
        if msg_id not in self._streamable:
            return False
        if interval_us_ == 0:
            interval_us_ = self._defaults.get(msg_id, -1)
        if interval_us_ < 0:
            self._interval.pop(msg_id, None)
            self._next_us.pop(msg_id, None)
        else:
            self._interval[msg_id] = max(interval_us_, 1000)
            self._next_us[msg_id] = now_us
        self._earliest_us = min(self._next_us.values(), default=1 << 62)
        return True

    def due(self, now_us: int) -> list[int]:
        """Message ids due at or before now_us, in id order; advances their schedules."""
        if now_us < self._earliest_us:
            return []
        due = []
        for msg_id, next_us in self._next_us.items():
            if next_us <= now_us:
                due.append(msg_id)
                interval = self._interval[msg_id]
                skipped = (now_us - next_us) // interval  # never burst to catch up
                self._next_us[msg_id] = next_us + (skipped + 1) * interval
        self._earliest_us = min(self._next_us.values(), default=1 << 62)
        return sorted(due)
