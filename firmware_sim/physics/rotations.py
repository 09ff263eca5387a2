"""Exponential/log maps of unit quaternions, vectorised; what an attitude integrator needs.

Kept next to the physics (not in flightmath) because only an integrator needs them. The physics
calls these every 2.5 ms for a handful of rows, where numpy's per-call overhead, not arithmetic,
is the cost: each function uses as few numpy calls as its formula allows.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath import quaternion

F64 = NDArray[np.float64]
_SMALLEST = 5e-324  # the smallest positive float: max(angle, it) only differs at angle 0


def norm_last(v: F64) -> F64:
    """Euclidean norms over the last axis, kept as a length-1 axis: np.linalg.norm's own
    formula (so the same bits) without its Python-level dispatch."""
    return np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))


def from_rotation_vector(rotvec: F64) -> F64:
    """Unit quaternions (..., 4) rotating by |r| about r/|r| for rotation vectors (..., 3)."""
    angle = norm_last(rotvec)
    half = 0.5 * angle
    out = np.empty(rotvec.shape[:-1] + (4,))
    np.cos(half, out=out[..., :1])
    # sin(a/2)/a -> 1/2 as a -> 0, and is exactly 1/2 in floats below a = 1e-8 (sin x == x
    # there); at a = 0 the vector is zero, so any finite scale gives the exact (1, 0, 0, 0).
    np.multiply(rotvec, np.sin(half) / np.maximum(angle, _SMALLEST), out=out[..., 1:])
    return out


def to_rotation_vector(q: F64) -> F64:
    """Rotation vectors (..., 3) of quaternions (..., 4), taking the short way round."""
    q = np.where(q[..., :1] < 0, -q, q)
    vec = q[..., 1:]
    sin_half = norm_last(vec)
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
