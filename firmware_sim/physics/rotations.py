"""Exponential/log maps of unit quaternions, vectorised; what an attitude integrator needs.

Kept next to the physics (not in flightmath) because only an integrator needs them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath import quaternion

F64 = NDArray[np.float64]


def from_rotation_vector(rotvec: F64) -> F64:
    """Unit quaternions (..., 4) rotating by |r| about r/|r| for rotation vectors (..., 3)."""
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    # sin(a/2)/a -> 1/2 as a -> 0; the series keeps tiny steps exact.
    small = angle < 1e-8
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(angle / 2) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(angle / 2), rotvec * scale], axis=-1)


def to_rotation_vector(q: F64) -> F64:
    """Rotation vectors (..., 3) of quaternions (..., 4), taking the short way round."""
    q = np.where(q[..., :1] < 0, -q, q)
    vec = q[..., 1:]
    sin_half = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(sin_half, q[..., :1])
    small = sin_half < 1e-8
    return vec * np.where(small, 2.0, angle / np.where(small, 1.0, sin_half))


def error_body(q: F64, q_sp: F64) -> F64:
    """Rotation (body frame) that takes attitude q to q_sp: conj(q) * q_sp, canonical (w >= 0)."""
    q_err = quaternion.multiply(quaternion.conjugate(q), q_sp)
    return np.where(q_err[..., :1] < 0, -q_err, q_err)


def yaw_only(q: F64) -> F64:
    """The same heading with roll and pitch removed: how a vehicle sits on flat ground."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = np.zeros_like(q)
    out[..., 0], out[..., 3] = np.cos(yaw / 2), np.sin(yaw / 2)
    return out
