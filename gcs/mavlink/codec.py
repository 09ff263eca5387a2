"""Pure MAVLink 2 codec: bytes in, bytes out, every timestamp passed in by the caller.

One `Encoder` per link, because the MAVLink sequence number is per sender per link and the
receiver counts gaps in it as loss. One `Decoder` per link, because pymavlink's parser keeps
partial-frame state between datagrams.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gcs.mavlink import fast, ids
from gcs.mavlink._dialect import mav

GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER, what ground stations use
AUTOPILOT_COMPID = ids.MAV_COMP_ID_AUTOPILOT1

# SET_ATTITUDE_TARGET type_mask: ignore roll, pitch and yaw body rates (bits 1, 2, 4).
ATTITUDE_IGNORE_BODY_RATES = 7
# SET_POSITION_TARGET_LOCAL_NED type_mask bits (POSITION_TARGET_TYPEMASK).
_IGNORE_POS = 1 | 2 | 4
_IGNORE_VEL = 8 | 16 | 32
_IGNORE_ACC = 64 | 128 | 256
_IGNORE_YAW_RATE = 2048
_FORCE_ARM_MAGIC = 21196
_NAN = float("nan")
_UNKNOWN_COVARIANCE = (_NAN,) * 21


@dataclass(frozen=True)
class Frame:
    """One decoded MAVLink frame with the bytes it came in (for the recorder)."""

    msg: Any  # a pymavlink message; read fields by name, type via msg_type
    msg_type: str  # "HEARTBEAT", ..., "UNKNOWN_<id>" or "BAD_DATA"
    sysid: int
    compid: int
    seq: int
    raw: bytes


class Encoder:
    """Packs the ground station's messages; keeps only the link's sequence counter."""

    def __init__(self, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.sysid = sysid
        self.compid = compid
        self._mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)

    def _pack(self, msg: Any) -> bytes:
        raw = bytes(msg.pack(self._mav))
        self._mav.seq = (self._mav.seq + 1) % 256
        return raw

    def _pack_hot(self, msg_id: int, wire_values: tuple[Any, ...]) -> bytes:
        """A hot message (`gcs.mavlink.fast`) from its values in wire order: same bytes, faster."""
        raw = fast.encode(msg_id, wire_values, self.sysid, self.compid, self._mav.seq)
        self._mav.seq = (self._mav.seq + 1) % 256
        return raw

    def heartbeat(self) -> bytes:
        # custom_mode, type, autopilot, base_mode, system_status, mavlink_version
        return self._pack_hot(
            mav.MAVLINK_MSG_ID_HEARTBEAT,
            (0, mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, mav.MAV_STATE_ACTIVE, 3),
        )

    def command_long(
        self,
        target_system: int,
        command: int,
        params: Sequence[float] = (),
        *,
        confirmation: int = 0,
        target_component: int = AUTOPILOT_COMPID,
    ) -> bytes:
        """COMMAND_LONG; missing params are 0. `confirmation` counts retransmissions."""
        if len(params) > 7:
            raise ValueError(f"COMMAND_LONG has 7 params, got {len(params)}")
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        return self._pack(
            mav.MAVLink_command_long_message(target_system, target_component, command, confirmation, *p)
        )

    def set_attitude_target(
        self,
        time_boot_ms: int,
        target_system: int,
        q_wxyz: Sequence[float],
        thrust: float,
        type_mask: int = ATTITUDE_IGNORE_BODY_RATES,
        body_rates_frd_rad_s: Sequence[float] = (0.0, 0.0, 0.0),
        target_component: int = AUTOPILOT_COMPID,
    ) -> bytes:
        """q rotates NED into body FRD (PX4/MAVLink); thrust normalised 0..1."""
        roll, pitch, yaw = (float(x) for x in body_rates_frd_rad_s)
        w, x, y, z = (float(v) for v in q_wxyz)
        # Wire order: time_boot_ms, q[4], body rates, thrust, target, component, type_mask.
        return self._pack_hot(
            mav.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET,
            (int(time_boot_ms) & 0xFFFFFFFF, w, x, y, z, roll, pitch, yaw, float(thrust),
             target_system, target_component, type_mask),
        )  # fmt: skip

    def set_position_target_local_ned(
        self,
        time_boot_ms: int,
        target_system: int,
        pos_ned_m: Sequence[float] | None,
        vel_ned_m_s: Sequence[float] | None = None,
        yaw_rad: float | None = None,
        target_component: int = AUTOPILOT_COMPID,
    ) -> bytes:
        """Position and/or velocity setpoint in the shared local NED frame; None = ignored."""
        mask = _IGNORE_ACC | _IGNORE_YAW_RATE
        if pos_ned_m is None:
            mask |= _IGNORE_POS
        if vel_ned_m_s is None:
            mask |= _IGNORE_VEL
        if yaw_rad is None:
            mask |= mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
        x, y, z = (float(v) for v in (pos_ned_m if pos_ned_m is not None else (0, 0, 0)))
        vx, vy, vz = (float(v) for v in (vel_ned_m_s if vel_ned_m_s is not None else (0, 0, 0)))
        return self._pack(
            mav.MAVLink_set_position_target_local_ned_message(
                time_boot_ms=int(time_boot_ms) & 0xFFFFFFFF,
                target_system=target_system,
                target_component=target_component,
                coordinate_frame=mav.MAV_FRAME_LOCAL_NED,
                type_mask=mask,
                x=x, y=y, z=z, vx=vx, vy=vy, vz=vz,
                afx=0.0, afy=0.0, afz=0.0,
                yaw=float(yaw_rad) if yaw_rad is not None else 0.0,
                yaw_rate=0.0,
            )
        )  # fmt: skip

    def vision_odometry(
        self,
        usec: int,
        ned_m: Sequence[float],
        q_wxyz: Sequence[float],
        vel_ned_m_s: Sequence[float],
    ) -> bytes:
        """An external-vision sample as ODOMETRY: position, attitude (body to the local frame) and
        velocity, all in one local NED frame (frame and child frame MAV_FRAME_LOCAL_NED, so PX4
        reads the velocity as NED, not body); body rates and covariances unknown (NaN: PX4's EKF2
        then takes its EKF2_EV*_NOISE parameters), estimator VISION (the type PX4 routes to EKF2;
        MOCAP goes to another topic), quality 100."""
        north, east, down = (float(v) for v in ned_m)
        qw, qx, qy, qz = (float(v) for v in q_wxyz)
        vn, ve, vd = (float(v) for v in vel_ned_m_s)
        return self._pack_hot(
            mav.MAVLINK_MSG_ID_ODOMETRY,
            (
                int(usec), north, east, down, qw, qx, qy, qz, vn, ve, vd,
                _NAN, _NAN, _NAN, *_UNKNOWN_COVARIANCE, *_UNKNOWN_COVARIANCE,
                mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_NED, 0, mav.MAV_ESTIMATOR_TYPE_VISION, 100,
            ),
        )  # fmt: skip

    def set_gps_global_origin(self, target_system: int, lat_e7: int, lon_e7: int, alt_mm: int) -> bytes:
        return self._pack(mav.MAVLink_set_gps_global_origin_message(target_system, lat_e7, lon_e7, alt_mm, 0))

    def timesync(self, tc1_ns: int, ts1_ns: int) -> bytes:
        """A TIMESYNC; a response to a request carries our clock in tc1, its ts1 back."""
        return self._pack_hot(mav.MAVLINK_MSG_ID_TIMESYNC, (int(tc1_ns), int(ts1_ns)))


# COMMAND_LONG parameter builders: the command number and its 7 params, no packing, so the
# command tracker can resend the same command with a bumped confirmation.
def arm_params(arm: bool, force: bool = False) -> tuple[int, tuple[float, ...]]:
    return ids.MAV_CMD_COMPONENT_ARM_DISARM, (
        1.0 if arm else 0.0,
        float(_FORCE_ARM_MAGIC) if force else 0.0,
    )


def px4_set_mode_params(main_mode: int, sub_mode: int = 0) -> tuple[int, tuple[float, ...]]:
    """DO_SET_MODE as PX4 reads it: base flags CUSTOM_MODE_ENABLED, main and sub mode."""
    base = float(ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    return ids.MAV_CMD_DO_SET_MODE, (base, float(main_mode), float(sub_mode))


def takeoff_params(altitude_m: float, yaw_rad: float = _NAN) -> tuple[int, tuple[float, ...]]:
    """NAV_TAKEOFF; param7 is the target altitude (PX4: AMSL), lat/lon NaN = here."""
    return ids.MAV_CMD_NAV_TAKEOFF, (_NAN, 0.0, 0.0, yaw_rad, _NAN, _NAN, float(altitude_m))


def land_params() -> tuple[int, tuple[float, ...]]:
    """NAV_LAND where the vehicle is (NaN lat/lon/alt = current position, PX4 convention)."""
    return ids.MAV_CMD_NAV_LAND, (0.0, 0.0, 0.0, _NAN, _NAN, _NAN, _NAN)


def request_message_params(message_id: int) -> tuple[int, tuple[float, ...]]:
    """MAV_CMD_REQUEST_MESSAGE: send `message_id` once."""
    return ids.MAV_CMD_REQUEST_MESSAGE, (float(message_id),)


def message_interval_params(message_id: int, rate_hz: float) -> tuple[int, tuple[float, ...]]:
    """SET_MESSAGE_INTERVAL: param2 in microseconds; rate <= 0 stops the stream (-1)."""
    interval_us = 1e6 / rate_hz if rate_hz > 0 else -1.0
    return ids.MAV_CMD_SET_MESSAGE_INTERVAL, (float(message_id), interval_us)


class Decoder:
    """Datagrams to frames, never raising: garbage and bad CRCs are counted in `bad_frames`."""

    def __init__(self) -> None:
        self._mav = _fresh_parser()
        self.bad_frames = 0

    def decode(self, data: bytes) -> list[Frame]:
        parts = fast.split_frames(data)
        if parts is None:
            return self._decode_slow(data)
        frames: list[Frame] = []
        for part in parts:
            hot = fast.decode_one(part)
            if hot is None:
                frames += self._decode_slow(part)
                continue
            msg, msg_type, sysid, compid, seq = hot
            frames.append(Frame(msg, msg_type, sysid, compid, seq, bytes(part)))
        return frames

    def _decode_slow(self, data: bytes) -> list[Frame]:
        try:
            msgs = self._mav.parse_buffer(data) or []
        except Exception:  # pymavlink raises assorted types on malformed headers
            self.bad_frames += 1
            self._mav = _fresh_parser()
            return []
        if self._mav.buf_len() > 0:
            # UDP keeps frame boundaries, so bytes left over at a datagram's end are a
            # truncated frame; dropping them keeps it from swallowing the next datagram.
            self.bad_frames += 1
            self._mav = _fresh_parser()
        frames: list[Frame] = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.bad_frames += 1
                continue
            frames.append(_frame(msg))
        return frames


def _fresh_parser() -> Any:
    parser = mav.MAVLink(None)
    parser.robust_parsing = True  # bad input becomes BAD_DATA instead of MAVError
    return parser


def _frame(msg: Any) -> Frame:
    raw = bytes(msg.get_msgbuf())
    # Header fields from the raw bytes: UNKNOWN_<id> messages carry no parsed header.
    if raw[0] == mav.PROTOCOL_MARKER_V2:
        seq, sysid, compid = raw[4], raw[5], raw[6]
    else:
        seq, sysid, compid = raw[2], raw[3], raw[4]
    return Frame(msg=msg, msg_type=msg.get_type(), sysid=sysid, compid=compid, seq=seq, raw=raw)
