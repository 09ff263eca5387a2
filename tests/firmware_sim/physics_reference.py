"""The physics step in its plain textbook form (firmware_sim before the per-call tuning): the
oracle that tests/firmware_sim/test_sim_physics_equivalence.py holds the tuned step to."""

from __future__ import annotations

import numpy as np

from firmware_sim.physics.state import ActuatorCommands, FleetState, PhysicalParams
from flightmath import quaternion
from flightmath.frames import paper_to_ned

G = 9.81
RATE_TAU = 0.02


def from_rotation_vector(r: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    small = angle < 1e-8
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(angle / 2) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(angle / 2), r * scale], axis=-1)


def to_rotation_vector(q: np.ndarray) -> np.ndarray:
    q = np.where(q[..., :1] < 0, -q, q)
    sin_half = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2 * np.arctan2(sin_half, q[..., :1])
    small = sin_half < 1e-8
    return q[..., 1:] * np.where(small, 2.0, angle / np.where(small, 1.0, sin_half))


def yaw_only(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(q, -1, 0)
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out = np.zeros_like(q)
    out[..., 0], out[..., 3] = np.cos(yaw / 2), np.sin(yaw / 2)
    return out


def step(
    s: FleetState, p: PhysicalParams, first_order: np.ndarray, cmd: ActuatorCommands, t_s: float, dt_s: float
) -> None:
    # Attitude.
    q_err = quaternion.multiply(quaternion.conjugate(s.q_body_to_ned), cmd.q_sp)
    err = np.where(q_err[..., :1] < 0, -q_err, q_err)
    att = cmd.attitude_enabled[:, None]
    rate_sp = np.where(att, 2.0 * err[:, 1:] * p.att_p, 0.0) + cmd.rate_ff_body_rad_s
    rate_sp = np.clip(rate_sp, -p.max_rate_rad_s, p.max_rate_rad_s)
    rate = s.rate_body_rad_s + (rate_sp - s.rate_body_rad_s) * (dt_s / RATE_TAU)
    frac = (1.0 - np.exp(-dt_s / p.attitude_tau_s))[:, None]
    simple = np.where(att, to_rotation_vector(err) * frac / dt_s, cmd.rate_ff_body_rad_s)
    rate = np.where(first_order[:, None], simple, rate)
    q = quaternion.multiply(s.q_body_to_ned, from_rotation_vector(rate * dt_s))
    s.q_body_to_ned = q / np.linalg.norm(q, axis=1, keepdims=True)
    s.rate_body_rad_s = rate
    # Translation, equation (2.1).
    m = p.mass_kg
    thrust01 = np.where(cmd.motors_on, np.clip(cmd.thrust_sp, 0.0, 1.0), 0.0)
    s.thrust_n = thrust01 * m * G / p.hover_thrust
    w, x, y, z = s.q_body_to_ned.T
    body_z = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)
    force = -s.thrust_n[:, None] * body_z
    acc = force / m[:, None] - (p.drag_n_s_m / m)[:, None] * (s.vel_ned_m_s - p.wind_ned_m_s)
    acc[:, 2] += G
    d = paper_to_ned([0.001 * np.sin(2 * t_s), 0.003 * np.sin(3 * t_s), 0.004 * np.cos(5 * t_s)])
    acc += np.where(p.paper_disturbance[:, None], d, 0.0)
    before = s.pos_ned_m
    s.vel_ned_m_s = s.vel_ned_m_s + acc * dt_s
    s.pos_ned_m = s.pos_ned_m + s.vel_ned_m_s * dt_s
    # Ground contact.
    below = s.pos_ned_m[:, 2] >= 0.0
    lifting = -force[:, 2] > m * G
    s.pos_ned_m[below, 2] = 0.0
    s.vel_ned_m_s[below, 2] = np.minimum(s.vel_ned_m_s[below, 2], 0.0)
    resting = below & ~lifting
    s.pos_ned_m[resting, :2] = before[resting, :2]
    s.vel_ned_m_s[resting] = 0.0
    s.rate_body_rad_s[resting] = 0.0
    s.q_body_to_ned[resting] = yaw_only(s.q_body_to_ned[resting])
    s.on_ground = resting
