"""Equation (3.1) both ways: thrust-plus-gravity acceleration ↔ attitude and normalised thrust.

All vectors are NED. A multicopter pushes along its body −z (FRD); PX4 normalises thrust so
that 1.0 is the maximum, and MPC_THR_HOVER is the fraction that balances gravity, so the
maximum specific thrust is g / hover_thrust and the mass cancels out of the mapping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flightmath import quaternion

F64 = NDArray[np.float64]
GRAVITY_NED_M_S2 = np.array([0.0, 0.0, 9.81])


@dataclass(frozen=True)
class ThrustLimits:
    """Limits applied when turning an acceleration into a setpoint."""

    hover_thrust: float = 0.5
    max_tilt_rad: float = np.deg2rad(35.0)
    thrust_min: float = 0.05
    thrust_max: float = 0.95
    gravity_m_s2: float = 9.81


def attitude_thrust_from_accel(
    u_ned_m_s2: ArrayLike, yaw_rad: ArrayLike, limits: ThrustLimits
) -> tuple[F64, F64, NDArray[np.bool_]]:
    """Attitude q (..., 4) and thrust 0..1 (...) that realise the virtual input u (..., 3).

    u is (3.1) in NED: the acceleration from thrust and gravity together, drag excluded, so a
    hovering vehicle has u = 0. The tilt limit keeps the vertical component (PX4 does the same) and
    shrinks the horizontal one; the thrust limit clips the magnitude. The third result flags
    the setpoints that were limited.
    """
    # Component-wise on (...,) arrays: the same arithmetic as the vector form (see the tests'
    # textbook version, which this matches bit for bit), at a third of the numpy calls; the
    # ground station runs it every tick for the whole fleet.
    g = limits.gravity_m_s2
    u = np.asarray(u_ned_m_s2, dtype=np.float64)
    tx, ty, tz = u[..., 0], u[..., 1], u[..., 2] - g  # what the rotors must push, NED
    # Rotors cannot pull downwards: an upward push is kept, however small.
    no_lift = -tz < 1e-6 * g
    up = np.where(no_lift, 1e-6 * g, -tz)
    horiz_norm = np.sqrt(tx * tx + ty * ty)
    max_horiz = up * np.tan(limits.max_tilt_rad)
    tilted = horiz_norm > max_horiz
    scale = np.where(tilted, max_horiz / np.maximum(horiz_norm, 1e-12), 1.0)
    tx, ty, tz = tx * scale, ty * scale, -up
    length = np.sqrt(tx * tx + ty * ty + tz * tz)
    z = (-tx / length, -ty / length, -tz / length)  # body z (down) in NED

    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), length.shape)
    # body x ⟂ the yaw's lateral axis keeps the ZYX yaw exact, as PX4's bodyzToAttitude does.
    x = _cross((-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)), z)
    x_len = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    x = (x[0] / x_len, x[1] / x_len, x[2] / x_len)
    y = _cross(z, x)
    rot = np.empty((*length.shape, 3, 3))
    for col, axis in enumerate((x, y, z)):
        for row in range(3):
            rot[..., row, col] = axis[row]
    q = quaternion.from_rotation_matrix(rot)

    raw = length * limits.hover_thrust / g
    thrust = np.clip(raw, limits.thrust_min, limits.thrust_max)
    return q, thrust, tilted | no_lift | (thrust != raw)


def _cross(a: tuple[F64, F64, F64], b: tuple[F64, F64, F64]) -> tuple[F64, F64, F64]:
    """a × b of component triples, term by term as `np.cross` computes it."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def accel_from_attitude_thrust(
    q: ArrayLike, thrust: ArrayLike, hover_thrust: ArrayLike, gravity_m_s2: float = 9.81
) -> F64:
    """Specific thrust in NED from attitude and normalised thrust; add gravity to get u."""
    specific = np.asarray(thrust, np.float64) * gravity_m_s2 / np.asarray(hover_thrust, np.float64)
    body = np.zeros((*np.shape(specific), 3))
    body[..., 2] = -specific
    return quaternion.rotate(q, body)
