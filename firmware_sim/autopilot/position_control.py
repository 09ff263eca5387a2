"""PX4-like multicopter position controller, pure and vectorised over the fleet.

Position P -> velocity setpoint (limited) -> velocity PID -> acceleration setpoint, which is (3.1)'s
u (thrust plus gravity), mapped to attitude and thrust by flightmath exactly as a ground
controller maps it. Gains are PX4's defaults (MPC_XY_P, MPC_Z_P, MPC_*_VEL_P_ACC, *_I_ACC,
*_D_ACC); as PX4's PositionControl, the D term acts on the measured velocity's derivative,
low-passed at MPC_VELD_LP, not on the error, so a velocity setpoint's step meets no kick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flightmath.thrust_attitude import ThrustLimits, attitude_thrust_from_accel

F64 = NDArray[np.float64]

POS_P = np.array([0.95, 0.95, 1.0])
VEL_P = np.array([1.8, 1.8, 4.0])
VEL_I = np.array([0.4, 0.4, 2.0])
# PX4 SIH (read from it, 2026-12-18): MPC_XY_VEL_D_ACC 0.2, MPC_Z_VEL_D_ACC 0, MPC_VELD_LP 5 Hz.
# Without it the mock's velocity answered a step ~30 % faster than PX4's (docs/px4-conformance.md).
VEL_D = np.array([0.2, 0.2, 0.0])
VELOCITY_DERIVATIVE_CUTOFF_HZ = 5.0
INTEGRATOR_LIMIT_M_S2 = 3.0
THRUST_MIN, THRUST_MAX = 0.12, 1.0  # MPC_THR_MIN, MPC_THR_MAX


@dataclass(frozen=True)
class PositionTargets:
    """Per-axis targets; NaN means 'not controlled' (position) or 'no feed-forward' (velocity)."""

    pos_ned_m: F64  # (n, 3)
    vel_ned_m_s: F64  # (n, 3)
    yaw_rad: F64  # (n,)


@dataclass(frozen=True)
class VelocityLimits:
    xy_m_s: F64  # (n,)
    up_m_s: F64  # (n,)
    down_m_s: F64  # (n,)
    tilt_max_rad: F64  # (n,)


def velocity_setpoint(pos: F64, targets: PositionTargets, limits: VelocityLimits) -> F64:
    """Position error times MPC_*_P plus feed-forward, limited like PX4 (horizontal norm, z)."""
    ff = np.nan_to_num(targets.vel_ned_m_s, nan=0.0)
    err = np.nan_to_num(targets.pos_ned_m - pos, nan=0.0)
    vel_sp = err * POS_P + ff
    xy_norm = np.linalg.norm(vel_sp[:, :2], axis=1)
    scale = np.minimum(1.0, limits.xy_m_s / np.maximum(xy_norm, 1e-9))
    vel_sp[:, :2] *= scale[:, None]
    vel_sp[:, 2] = np.clip(vel_sp[:, 2], -limits.up_m_s, limits.down_m_s)
    return vel_sp


def velocity_derivative(vel: F64, last_vel: F64, last_derivative: F64, dt_s: float) -> F64:
    """The velocity's derivative (n, 3), m/s^2, through PX4's first-order low-pass (MPC_VELD_LP)."""
    rc = 1.0 / (2.0 * np.pi * VELOCITY_DERIVATIVE_CUTOFF_HZ)
    alpha = dt_s / (dt_s + rc)
    return last_derivative + alpha * ((vel - last_vel) / dt_s - last_derivative)


def control(
    pos: F64,
    vel: F64,
    vel_derivative: F64,
    targets: PositionTargets,
    limits: VelocityLimits,
    integrator: F64,
    hover_thrust: F64,
    dt_s: float,
) -> tuple[F64, F64, F64]:
    """Attitude setpoints (n, 4), thrust (n,) and the updated integrator (n, 3)."""
    vel_err = velocity_setpoint(pos, targets, limits) - vel
    integrator = np.clip(integrator + vel_err * VEL_I * dt_s, -INTEGRATOR_LIMIT_M_S2, INTEGRATOR_LIMIT_M_S2)
    u_ned = vel_err * VEL_P + integrator - vel_derivative * VEL_D
    thrust = np.empty(len(pos))
    q = np.empty((len(pos), 4))
    # Grouping by tilt limit keeps ThrustLimits scalar; fleets normally share one value.
    for tilt in np.unique(limits.tilt_max_rad):
        rows = limits.tilt_max_rad == tilt
        unit = ThrustLimits(hover_thrust=1.0, max_tilt_rad=float(tilt), thrust_min=0.0, thrust_max=np.inf)
        q[rows], thrust_rows, _ = attitude_thrust_from_accel(u_ned[rows], targets.yaw_rad[rows], unit)
        thrust[rows] = thrust_rows * hover_thrust[rows]
    return q, np.clip(thrust, THRUST_MIN, THRUST_MAX), integrator
