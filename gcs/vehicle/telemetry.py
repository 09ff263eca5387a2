"""What the ground station knows of one vehicle, converted once from MAVLink into typed values.

Frames: positions and velocities in the mission's common NED frame (`gcs.vehicle.frames`): a
vehicle's own LOCAL_POSITION_NED enters it through its GPS_GLOBAL_ORIGIN, and until both its
origin and the site are known its position is None. Attitude q rotates NED into body FRD (the
frames' rotation, ~1e-5 rad across a field, is not applied). Times: `*_time_s` are the
vehicle's own stamps (time_boot_ms / 1000: each vehicle's own boot clock, so stamps of two
vehicles are not comparable); `last_heartbeat_s` is ground-station Clock time.

Order: a stamped sample (`SAMPLE_STAMPS`) older than, or as old as, the newest of its type
already applied is dropped and counted in `TelemetryTracker.freshness.stale`; a large step back
after a silence is a reboot and is applied (the rule: `gcs.vehicle.freshness`).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from flightmath.geodesy import GeoPoint
from gcs.mavlink import ids
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.freshness import SampleFreshness, Verdict
from gcs.vehicle.velocity import VelocityBiasObserver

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
    origin_lat_lon_alt: Vec3 | None = None  # GPS_GLOBAL_ORIGIN: degrees, degrees, m AMSL
    home_ned_m: Vec3 | None = None  # HOME_POSITION, in the common frame
    prearm_ok: bool | None = None  # SYS_STATUS health of MAV_SYS_STATUS_PREARM_CHECK
    battery_remaining: float | None = None  # SYS_STATUS, 0..1; None: not reported (-1)
    estimator_flags: int | None = None  # ESTIMATOR_STATUS.flags (ESTIMATOR_STATUS_FLAGS)
    preflight_text: str = ""  # the autopilot's last "Preflight Fail" / "Arming denied" text
    system_status: int = 0
    last_heartbeat_s: float | None = None
    heartbeats: int = 0

    @property
    def height_above_home_m(self) -> float | None:
        if self.pos_ned_m is None or self.home_ned_m is None:
            return None
        return self.home_ned_m[2] - self.pos_ned_m[2]

    @property
    def speed_m_s(self) -> float | None:
        if self.vel_ned_m_s is None:
            return None
        return sum(v * v for v in self.vel_ned_m_s) ** 0.5


Handler = Callable[[VehicleTelemetry, Any, "TelemetryTracker"], VehicleTelemetry]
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


def _heartbeat(tel: VehicleTelemetry, msg: Any, tr: TelemetryTracker) -> VehicleTelemetry:
    main, sub = ids.px4_modes(msg.custom_mode)
    return _with(
        tel,
        armed=bool(msg.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED),
        px4_main_mode=main,
        px4_sub_mode=sub,
        system_status=msg.system_status,
        last_heartbeat_s=tr.now_s,
        heartbeats=tel.heartbeats + 1,
    )


def _stamp(tel: VehicleTelemetry, t_s: float) -> float:
    return t_s if tel.time_s is None else max(tel.time_s, t_s)


def _local_position(tel: VehicleTelemetry, msg: Any, tr: TelemetryTracker) -> VehicleTelemetry:
    t_s = msg.time_boot_ms / 1000.0
    pos, vel = (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz)
    if tr.velocity is not None:
        vel = tr.velocity.correct(t_s, pos, vel)
    to_common = tr.frame.to_common
    if to_common is None and tr.frame.refresh():
        to_common = tr.frame.to_common
        tel = _with(tel, home_ned_m=tr.home_in_common())
    if to_common is None:  # no origin yet: nowhere in the mission frame
        return _with(tel, time_s=_stamp(tel, t_s), pos_time_s=t_s)
    return _with(
        tel, time_s=_stamp(tel, t_s), pos_ned_m=to_common.position(pos), vel_ned_m_s=to_common.vector(vel),
        pos_time_s=t_s,
    )  # fmt: skip


def _gps_global_origin(tel: VehicleTelemetry, msg: Any, tr: TelemetryTracker) -> VehicleTelemetry:
    origin = GeoPoint.from_mavlink(msg.latitude, msg.longitude, msg.altitude)
    tr.frame.on_origin(origin)
    return _with(
        tel, origin_lat_lon_alt=(origin.lat_deg, origin.lon_deg, origin.alt_m), home_ned_m=tr.home_in_common()
    )


def _attitude_quaternion(tel: VehicleTelemetry, msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    t_s = msg.time_boot_ms / 1000.0
    return _with(
        tel,
        time_s=_stamp(tel, t_s),
        q_wxyz=(msg.q1, msg.q2, msg.q3, msg.q4),
        ang_vel_frd_rad_s=(msg.rollspeed, msg.pitchspeed, msg.yawspeed),
        att_time_s=t_s,
    )


def _extended_sys_state(tel: VehicleTelemetry, msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    return _with(tel, landed_state=msg.landed_state)


def _home_position(tel: VehicleTelemetry, msg: Any, tr: TelemetryTracker) -> VehicleTelemetry:
    tr.home_local_ned_m = (msg.x, msg.y, msg.z)  # PX4 states home in its own local frame too
    return _with(tel, home_ned_m=tr.home_in_common())


def _sys_status(tel: VehicleTelemetry, msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    battery = None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0
    if battery != tel.battery_remaining:
        tel = _with(tel, battery_remaining=battery)
    prearm = ids.MAV_SYS_STATUS_PREARM_CHECK
    # PX4 (SIH measured) sets the bit in health once its checks pass, never in present: a set
    # health bit is a pass; a clear one counts only where present says the bit is reported.
    passed = bool(msg.onboard_control_sensors_health & prearm)
    if not passed and not msg.onboard_control_sensors_present & prearm:
        return tel if tel.prearm_ok is None else _with(tel, prearm_ok=None)
    ok = passed
    return tel if ok == tel.prearm_ok else _with(tel, prearm_ok=ok)


def _estimator_status(tel: VehicleTelemetry, msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    return tel if msg.flags == tel.estimator_flags else _with(tel, estimator_flags=msg.flags)


PREFLIGHT_PREFIXES = ("Preflight Fail", "Arming denied", "Preflight")


def _statustext(tel: VehicleTelemetry, msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    text = msg.text.rstrip("\x00")
    log.info("vehicle %d says: %s", tel.sysid, text)
    if text.startswith(PREFLIGHT_PREFIXES):
        return _with(tel, preflight_text=text)
    return tel


def _ignore(tel: VehicleTelemetry, _msg: Any, _tr: TelemetryTracker) -> VehicleTelemetry:
    return tel


HANDLERS: dict[str, Handler] = {
    "HEARTBEAT": _heartbeat,
    "LOCAL_POSITION_NED": _local_position,
    "ATTITUDE_QUATERNION": _attitude_quaternion,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "GPS_GLOBAL_ORIGIN": _gps_global_origin,
    "HOME_POSITION": _home_position,
    "SYS_STATUS": _sys_status,
    "ESTIMATOR_STATUS": _estimator_status,
    "STATUSTEXT": _statustext,
    # The state machine reads these itself.
    "COMMAND_ACK": _ignore,
    "TIMESYNC": _ignore,
    # Known, streamed by PX4 by default, and not needed: we fly on local NED + quaternion
    # (the charge is read from SYS_STATUS, whose rate is higher).
    **{
        name: _ignore
        for name in (
            "ATTITUDE", "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "GLOBAL_POSITION_INT",
            "ODOMETRY", "GPS_RAW_INT", "VFR_HUD", "DISTANCE_SENSOR", "SCALED_PRESSURE",
            "OPEN_DRONE_ID_LOCATION", "OPEN_DRONE_ID_SYSTEM", "CURRENT_MODE", "MESSAGE_INTERVAL",
            "ALTITUDE", "BATTERY_STATUS", "EXTENDED_SYS_STATE_EXT",
            "AUTOPILOT_VERSION", "PARAM_VALUE", "SYSTEM_TIME", "PING", "VIBRATION",
            "HIGHRES_IMU", "SCALED_IMU", "SERVO_OUTPUT_RAW", "UTM_GLOBAL_POSITION",
            "ESTIMATOR_SENSOR_BIAS", "CURRENT_EVENT_SEQUENCE", "EVENT", "MISSION_CURRENT",
            "PROTOCOL_VERSION", "COMPONENT_INFORMATION", "COMPONENT_METADATA", "LINK_NODE_STATUS",
        )
    },
}  # fmt: skip

# The samples judged by their own stamp (vehicle time, s): the streamed state, stamped when it
# was measured. GPS_GLOBAL_ORIGIN and HOME_POSITION carry the time their value was set and are
# repeated unchanged with it, so a repeat is no news but no fault either: they are not judged.
SAMPLE_STAMPS: dict[str, Callable[[Any], float]] = {
    "LOCAL_POSITION_NED": lambda msg: msg.time_boot_ms / 1000.0,
    "ATTITUDE_QUATERNION": lambda msg: msg.time_boot_ms / 1000.0,
}


class TelemetryTracker:
    """Applies inbound messages through `HANDLERS`; counts, and logs once, unknown types.

    `frame` places the vehicle's own local frame in the mission's; a vehicle alone (tests, a
    single aircraft) makes its own origin the site. `velocity_bias_tau_s` > 0 corrects the
    reported velocity towards the positions' derivative (`gcs.vehicle.velocity`).
    """

    def __init__(
        self, sysid: int = 0, frame: VehicleFrame | None = None, velocity_bias_tau_s: float = 0.0
    ) -> None:
        self.telemetry = VehicleTelemetry(sysid=sysid)
        self.frame = frame or VehicleFrame("", SiteReference(adopt_from=""))
        self.velocity = VelocityBiasObserver(velocity_bias_tau_s) if velocity_bias_tau_s > 0 else None
        self.home_local_ned_m: Vec3 | None = None
        self.now_s = 0.0
        self.unhandled: dict[str, int] = {}
        self.freshness = SampleFreshness()

    def apply(self, msg_type: str, msg: Any, now_s: float) -> VehicleTelemetry:
        handler = HANDLERS.get(msg_type)
        if handler is None:
            if msg_type not in self.unhandled:
                log.debug("vehicle %d: ignoring unhandled %s", self.telemetry.sysid, msg_type)
            self.unhandled[msg_type] = self.unhandled.get(msg_type, 0) + 1
            return self.telemetry
        self.now_s = now_s
        stamp = SAMPLE_STAMPS.get(msg_type)
        if stamp is not None:
            t_s = stamp(msg)
            verdict = self.freshness.judge(msg_type, t_s, now_s)
            if verdict is Verdict.STALE:
                return self.telemetry
            if verdict is Verdict.REBOOT:
                log.warning("vehicle %d: %s stamp went back to %.3f s: taken as a reboot",
                            self.telemetry.sysid, msg_type, t_s)  # fmt: skip
                self.telemetry = _with(self.telemetry, time_s=None)  # the old boot's stamps are void
        self.telemetry = handler(self.telemetry, msg, self)
        return self.telemetry

    def home_in_common(self) -> Vec3 | None:
        to_common = self.frame.to_common
        if to_common is None or self.home_local_ned_m is None:
            return None
        return to_common.position(self.home_local_ned_m)

    def set_sysid(self, sysid: int) -> None:
        self.telemetry = dataclasses.replace(self.telemetry, sysid=sysid)
