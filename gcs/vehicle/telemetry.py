"""What the ground station knows of one vehicle, converted once from MAVLink into typed values.

Frames: positions and velocities in the local NED frame all vehicles share (PX4's
LOCAL_POSITION_NED); attitude q rotates NED into body FRD. Times: `*_time_s` are the
vehicle's own stamps (time_boot_ms / 1000, i.e. simulated time in lockstep);
`last_heartbeat_s` is ground-station Clock time, because HEARTBEAT carries no stamp.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gcs.mavlink import ids

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class VehicleTelemetry:
    sysid: int = 0
    time_s: float | None = None  # latest vehicle stamp of any stamped message
    pos_ned_m: Vec3 | None = None
    vel_ned_m_s: Vec3 | None = None
    pos_time_s: float | None = None
    q_wxyz: Quat | None = None
    ang_vel_frd_rad_s: Vec3 | None = None
    att_time_s: float | None = None
    armed: bool = False
    px4_main_mode: int = 0
    px4_sub_mode: int = 0
    landed_state: int = ids.MAV_LANDED_STATE_UNDEFINED
    home_alt_amsl_m: float | None = None  # for NAV_TAKEOFF, whose altitude PX4 reads as AMSL
    system_status: int = 0
    last_heartbeat_s: float | None = None
    heartbeats: int = 0

    @property
    def height_m(self) -> float | None:
        """Height above the local origin (−down), the altitude the state machine flies to."""
        return None if self.pos_ned_m is None else -self.pos_ned_m[2]

    @property
    def speed_m_s(self) -> float | None:
        if self.vel_ned_m_s is None:
            return None
        return sum(v * v for v in self.vel_ned_m_s) ** 0.5


Handler = Callable[[VehicleTelemetry, Any, float], VehicleTelemetry]
_FIELDS = frozenset(f.name for f in dataclasses.fields(VehicleTelemetry))


def _with(tel: VehicleTelemetry, **changes: Any) -> VehicleTelemetry:
    """`dataclasses.replace` without its per-call introspection: this runs for every frame.

    The fields are plain values (no `__post_init__`, no `InitVar`), so copying the instance
    dict and applying the changes builds the same frozen object.
    """
    assert _FIELDS.issuperset(changes), set(changes) - _FIELDS
    new = object.__new__(VehicleTelemetry)
    new.__dict__.update(tel.__dict__)
    new.__dict__.update(changes)
    return new


def _heartbeat(tel: VehicleTelemetry, msg: Any, now_s: float) -> VehicleTelemetry:
    main, sub = ids.px4_modes(msg.custom_mode)
    return _with(
        tel,
        armed=bool(msg.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED),
        px4_main_mode=main,
        px4_sub_mode=sub,
        system_status=msg.system_status,
        last_heartbeat_s=now_s,
        heartbeats=tel.heartbeats + 1,
    )


def _stamp(tel: VehicleTelemetry, t_s: float) -> float:
    return t_s if tel.time_s is None else max(tel.time_s, t_s)


def _local_position(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    t_s = msg.time_boot_ms / 1000.0
    return _with(
        tel,
        time_s=_stamp(tel, t_s),
        pos_ned_m=(msg.x, msg.y, msg.z),
        vel_ned_m_s=(msg.vx, msg.vy, msg.vz),
        pos_time_s=t_s,
    )


def _attitude_quaternion(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    t_s = msg.time_boot_ms / 1000.0
    return _with(
        tel,
        time_s=_stamp(tel, t_s),
        q_wxyz=(msg.q1, msg.q2, msg.q3, msg.q4),
        ang_vel_frd_rad_s=(msg.rollspeed, msg.pitchspeed, msg.yawspeed),
        att_time_s=t_s,
    )


def _extended_sys_state(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    return _with(tel, landed_state=msg.landed_state)


def _global_position(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    # alt is AMSL and relative_alt is above home, both in mm: their difference is home.
    return _with(tel, home_alt_amsl_m=(msg.alt - msg.relative_alt) / 1000.0)


def _home_position(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    return _with(tel, home_alt_amsl_m=msg.altitude / 1000.0)


def _statustext(tel: VehicleTelemetry, msg: Any, _now_s: float) -> VehicleTelemetry:
    log.info("vehicle %d says: %s", tel.sysid, msg.text)
    return tel


def _ignore(tel: VehicleTelemetry, _msg: Any, _now_s: float) -> VehicleTelemetry:
    return tel


HANDLERS: dict[str, Handler] = {
    "HEARTBEAT": _heartbeat,
    "LOCAL_POSITION_NED": _local_position,
    "ATTITUDE_QUATERNION": _attitude_quaternion,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "GLOBAL_POSITION_INT": _global_position,
    "HOME_POSITION": _home_position,
    "STATUSTEXT": _statustext,
    # The state machine reads these itself.
    "COMMAND_ACK": _ignore,
    "TIMESYNC": _ignore,
    # Known, streamed by PX4 by default, and not needed: we fly on local NED + quaternion.
    **{
        name: _ignore
        for name in (
            "ATTITUDE", "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "SYS_STATUS",
            "ODOMETRY", "GPS_RAW_INT", "VFR_HUD",
            "ALTITUDE", "BATTERY_STATUS", "ESTIMATOR_STATUS", "EXTENDED_SYS_STATE_EXT",
            "AUTOPILOT_VERSION", "PARAM_VALUE", "SYSTEM_TIME", "PING", "VIBRATION",
            "HIGHRES_IMU", "SCALED_IMU", "SERVO_OUTPUT_RAW", "UTM_GLOBAL_POSITION",
            "ESTIMATOR_SENSOR_BIAS", "CURRENT_EVENT_SEQUENCE", "EVENT", "MISSION_CURRENT",
            "PROTOCOL_VERSION", "COMPONENT_INFORMATION", "COMPONENT_METADATA", "LINK_NODE_STATUS",
        )
    },
}  # fmt: skip


class TelemetryTracker:
    """Applies inbound messages through `HANDLERS`; counts, and logs once, unknown types."""

    def __init__(self, sysid: int = 0) -> None:
        self.telemetry = VehicleTelemetry(sysid=sysid)
        self.unhandled: dict[str, int] = {}

    def apply(self, msg_type: str, msg: Any, now_s: float) -> VehicleTelemetry:
        handler = HANDLERS.get(msg_type)
        if handler is None:
            if msg_type not in self.unhandled:
                log.debug("vehicle %d: ignoring unhandled %s", self.telemetry.sysid, msg_type)
            self.unhandled[msg_type] = self.unhandled.get(msg_type, 0) + 1
            return self.telemetry
        self.telemetry = handler(self.telemetry, msg, now_s)
        return self.telemetry

    def set_sysid(self, sysid: int) -> None:
        self.telemetry = dataclasses.replace(self.telemetry, sysid=sysid)
