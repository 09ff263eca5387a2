"""Offboard setpoints: validated, typed, never applied when invalid (PX4's type_mask rules)."""

from __future__ import annotations

import math
from dataclasses import dataclass

QUATERNION_NORM_TOLERANCE = 1e-3

# SET_ATTITUDE_TARGET type_mask bits (ATTITUDE_TARGET_TYPEMASK).
ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE = 1, 2, 4
ATT_IGNORE_THRUST, ATT_IGNORE_ATTITUDE = 64, 128
# SET_POSITION_TARGET_LOCAL_NED type_mask bits (POSITION_TARGET_TYPEMASK).
POS_IGNORE_X, POS_IGNORE_VX, POS_IGNORE_YAW, POS_IGNORE_YAW_RATE = 1, 8, 1024, 2048
MAV_FRAME_LOCAL_NED = 1


class SetpointRejected(ValueError):
    """A setpoint PX4 would not apply: non-finite, non-unit quaternion, thrust out of range."""


@dataclass(frozen=True)
class AttitudeSetpoint:
    q_ned_to_body: tuple[float, float, float, float] | None  # None: attitude ignored
    rates_body_rad_s: tuple[float, float, float]  # ignored components are 0
    thrust: float | None  # None: thrust ignored, keep the last one


@dataclass(frozen=True)
class PositionSetpoint:
    pos_ned_m: tuple[float, float, float]  # NaN: axis not position-controlled
    vel_ned_m_s: tuple[float, float, float]  # NaN: no velocity setpoint on that axis
    yaw_rad: float  # NaN: hold heading
    yaw_rate_rad_s: float  # 0 unless given


def _finite(values: tuple[float, ...], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise SetpointRejected(f"non-finite {what}")


def attitude_setpoint(
    type_mask: int,
    q: tuple[float, float, float, float],
    rates: tuple[float, float, float],
    thrust: float,
) -> AttitudeSetpoint:
    """SET_ATTITUDE_TARGET fields -> setpoint; q rotates NED into body FRD, thrust 0..1."""
    q_sp = None
    if not type_mask & ATT_IGNORE_ATTITUDE:
        _finite(q, "quaternion")
        if abs(math.sqrt(sum(c * c for c in q)) - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise SetpointRejected("quaternion is not unit")
        q_sp = q
    masks = (ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE)
    used_rates = tuple(0.0 if type_mask & bit else r for bit, r in zip(masks, rates, strict=True))
    _finite(used_rates, "body rate")
    thrust_sp = None
    if not type_mask & ATT_IGNORE_THRUST:
        _finite((thrust,), "thrust")
        if not 0.0 <= thrust <= 1.0:
            raise SetpointRejected("thrust outside 0..1")
        thrust_sp = thrust
    if q_sp is None and thrust_sp is None and type_mask & 7 == 7:
        raise SetpointRejected("everything ignored")
    return AttitudeSetpoint(q_sp, used_rates, thrust_sp)  # type: ignore[arg-type]


def position_setpoint(
    type_mask: int,
    frame: int,
    pos: tuple[float, float, float],
    vel: tuple[float, float, float],
    yaw: float,
    yaw_rate: float,
) -> PositionSetpoint:
    """SET_POSITION_TARGET_LOCAL_NED fields -> setpoint (MAV_FRAME_LOCAL_NED only)."""
    if frame != MAV_FRAME_LOCAL_NED:
        raise SetpointRejected(f"frame {frame} unsupported (only MAV_FRAME_LOCAL_NED)")
    pos_used = [not type_mask & (POS_IGNORE_X << i) for i in range(3)]
    vel_used = [not type_mask & (POS_IGNORE_VX << i) for i in range(3)]
    if not any(pos_used + vel_used):
        raise SetpointRejected("neither position nor velocity given")
    _finite(tuple(p for p, used in zip(pos, pos_used, strict=True) if used), "position")
    _finite(tuple(v for v, used in zip(vel, vel_used, strict=True) if used), "velocity")
    used_pos = tuple(p if used else math.nan for p, used in zip(pos, pos_used, strict=True))
    used_vel = tuple(v if used else math.nan for v, used in zip(vel, vel_used, strict=True))
    used_yaw = math.nan if type_mask & POS_IGNORE_YAW else yaw
    if not type_mask & POS_IGNORE_YAW and not math.isfinite(yaw):
        raise SetpointRejected("non-finite yaw")
    used_rate = 0.0 if type_mask & POS_IGNORE_YAW_RATE else yaw_rate
    _finite((used_rate,), "yaw rate")
    return PositionSetpoint(used_pos, used_vel, used_yaw, used_rate)  # type: ignore[arg-type]
