"""Hamilton quaternions (w, x, y, z), vectorised over leading axes.

Convention as in PX4 and MAVLink: a vehicle attitude quaternion q rotates body (FRD)
vectors into NED, v_ned = q ⊗ v_body ⊗ q*, i.e. it describes the rotation from the NED
frame to the body frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def normalize(q: ArrayLike) -> F64:
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])
# p ⊗ q = L(p) q, with L(p)[k, j] = _L_SIGN[k, j] * p[_L_INDEX[k, j]]:
#   w = pw qw − px qx − py qy − pz qz,   x = px qw + pw qx − pz qy + py qz,
#   y = py qw + pz qx + pw qy − px qz,   z = pz qw − py qx + px qy + pw qz.
_L_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_L_SIGN = np.array([[1, -1, -1, -1], [1, 1, -1, 1], [1, 1, 1, -1], [1, -1, 1, 1]], dtype=np.float64)


def conjugate(q: ArrayLike) -> F64:
    q = np.asarray(q, dtype=np.float64)
    return q * _CONJUGATE


def multiply(p: ArrayLike, q: ArrayLike) -> F64:
    """Hamilton product p ⊗ q, as one batched 4×4 matrix product (the fleet's physics and
    both ends' attitude maths call this every step, so its numpy call count matters)."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    return np.matmul(p[..., _L_INDEX] * _L_SIGN, q[..., None])[..., 0]


def to_rotation_matrix(q: ArrayLike) -> F64:
    """Body→NED rotation matrices shaped (..., 3, 3) from unit quaternions (..., 4)."""
    w, x, y, z = np.moveaxis(normalize(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def rotate(q: ArrayLike, v_body: ArrayLike) -> F64:
    """Rotate body vectors (..., 3) into NED with attitude q (..., 4)."""
    return np.einsum("...ij,...j->...i", to_rotation_matrix(q), np.asarray(v_body, np.float64))


def from_rotation_matrix(rot: ArrayLike) -> F64:
    """Unit quaternions (w >= 0) from rotation matrices (..., 3, 3); Shepperd's method."""
    rot = np.asarray(rot, dtype=np.float64)
    m00, m11, m22 = rot[..., 0, 0], rot[..., 1, 1], rot[..., 2, 2]
    trace = m00 + m11 + m22
    # The four candidate |components|; the largest gives the best-conditioned division.
    cand = np.stack([1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22])
    pick = np.argmax(cand, axis=0)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, pick[None], 0)[0], 1e-300)) * 2
    r21, r12 = rot[..., 2, 1], rot[..., 1, 2]
    r02, r20 = rot[..., 0, 2], rot[..., 2, 0]
    r10, r01 = rot[..., 1, 0], rot[..., 0, 1]
    if not pick.any():
        # Every row picks w (its largest component, as for any near-level attitude): only that
        # candidate is needed, and w = s/4 > 0 already; the same numbers as the general path.
        return normalize(np.stack([s / 4, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s], -1))
    options = np.stack(
        [
            np.stack([s / 4, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s], -1),
            np.stack([(r21 - r12) / s, s / 4, (r01 + r10) / s, (r02 + r20) / s], -1),
            np.stack([(r02 - r20) / s, (r01 + r10) / s, s / 4, (r12 + r21) / s], -1),
            np.stack([(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, s / 4], -1),
        ]
    )
    q = np.take_along_axis(options, pick[None, ..., None], 0)[0]
    q = np.where(q[..., :1] < 0, -q, q)
    return normalize(q)


def from_euler(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> F64:
    """Quaternion from ZYX (yaw, pitch, roll) Euler angles, as MAVLink ATTITUDE uses."""
    hr, hp, hy = (np.asarray(a, dtype=np.float64) / 2 for a in (roll_rad, pitch_rad, yaw_rad))
    cr, sr, cp, sp, cy, sy = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp), np.cos(hy), np.sin(hy)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def to_euler(q: ArrayLike) -> tuple[F64, F64, F64]:
    """ZYX Euler angles (roll, pitch, yaw) in radians from quaternions (..., 4)."""
    w, x, y, z = np.moveaxis(normalize(q), -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def euler_of(q: tuple[float, ...]) -> tuple[float, float, float]:
    """ZYX roll, pitch, yaw of one unit quaternion: `to_euler` in scalar math, which is 40 times
    faster for one sample (a vehicle's telemetry, a motion-capture frame)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw
