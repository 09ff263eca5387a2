"""Rigid-body-ish multicopter: equation (2.1) for translation, a PX4-like attitude loop.

Translation (2.1), NED: m a = R(q) [0, 0, -T] + m g - K (v - v_wind) + m d(t), with
T = thrust * m g / hover_thrust, integrated semi-implicitly (velocity first).

Attitude, model "px4": PX4's attitude P controller (rate_sp = 2 P imag(canonical(q^-1 q_sp)) plus
feed-forward, clipped to MC_*RATE_MAX), and the rate loop's closed-loop response modelled as a
first-order lag of RATE_LOOP_TAU_S. Model "first_order": the attitude moves towards the setpoint
along the shortest rotation with time constant attitude_tau_s (no rate limit).

A step runs 400 times per simulated second on arrays of a few rows, so numpy's per-call overhead
is what it costs: formulas are written with few calls (masks as factors, one gather for the
rotation column, no ground-contact work while everybody is airborne), each giving the bits the
textbook form gives (tests/firmware_sim/physics_reference.py checks that).
"""

from __future__ import annotations

import numpy as np

from firmware_sim.physics import rotations
from firmware_sim.physics.disturbance import paper_disturbance_ned_m_s2
from firmware_sim.physics.state import ActuatorCommands, FleetState, PhysicalParams
from flightmath import quaternion

GRAVITY_M_S2 = 9.81
_GRAVITY_NED = np.array([0.0, 0.0, GRAVITY_M_S2])
# Closed-loop bandwidth of a tuned PX4 rate loop is roughly 40-60 rad/s.
RATE_LOOP_TAU_S = 0.02


class RigidBodyPhysics:
    """The Physics protocol for a fleet of quadrotors; every array op spans the whole fleet."""

    def __init__(self, state: FleetState, params: PhysicalParams, first_order: np.ndarray):
        self.state = state
        self.params = params
        self.first_order = np.asarray(first_order, bool)  # (n,) which rows use the simple model

    def step(self, commands: ActuatorCommands, t_s: float, dt_s: float) -> None:
        self._step_attitude(commands, dt_s)
        self._step_translation(commands, t_s, dt_s)

    def _step_attitude(self, cmd: ActuatorCommands, dt_s: float) -> None:
        s, p = self.state, self.params
        err = rotations.error_body(s.q_body_to_ned, cmd.q_sp)
        att = cmd.attitude_enabled[:, None]
        # 2 err P where the attitude is controlled; the factor 2 is exact wherever it goes.
        rate_sp = err[:, 1:] * np.where(att, 2.0 * p.att_p, 0.0) + cmd.rate_ff_body_rad_s
        max_rate = p.max_rate_rad_s
        rate_sp = np.minimum(np.maximum(rate_sp, -max_rate), max_rate)  # np.clip, minus dispatch
        rate_px4 = s.rate_body_rad_s + (rate_sp - s.rate_body_rad_s) * (dt_s / RATE_LOOP_TAU_S)

        rate = rate_px4
        if self.first_order.any():
            # First-order model: a fraction of the remaining rotation each step.
            frac = (1.0 - np.exp(-dt_s / p.attitude_tau_s))[:, None]
            rate_simple = np.where(
                att, rotations.to_rotation_vector(err) * frac / dt_s, cmd.rate_ff_body_rad_s
            )
            rate = np.where(self.first_order[:, None], rate_simple, rate_px4)
        q = quaternion.multiply(s.q_body_to_ned, rotations.from_rotation_vector(rate * dt_s))
        s.q_body_to_ned = q / rotations.norm_last(q)
        s.rate_body_rad_s = rate

    def _step_translation(self, cmd: ActuatorCommands, t_s: float, dt_s: float) -> None:
        s, p = self.state, self.params
        m = p.mass_kg
        thrust01 = np.where(cmd.motors_on, np.minimum(np.maximum(cmd.thrust_sp, 0.0), 1.0), 0.0)
        s.thrust_n = thrust01 * m * GRAVITY_M_S2 / p.hover_thrust
        force_ned = _body_z_in_ned(s.q_body_to_ned) * -s.thrust_n[:, None]
        acc = force_ned / m[:, None] - (p.drag_n_s_m / m)[:, None] * (s.vel_ned_m_s - p.wind_ned_m_s)
        acc += _GRAVITY_NED
        disturbed = p.paper_disturbance
        if disturbed.any():
            acc += disturbed[:, None] * paper_disturbance_ned_m_s2(t_s)  # adds 0 where off
        before = s.pos_ned_m
        s.vel_ned_m_s = s.vel_ned_m_s + acc * dt_s
        s.pos_ned_m = s.pos_ned_m + s.vel_ned_m_s * dt_s
        if np.maximum.reduce(s.pos_ned_m[:, 2]) < 0.0:  # everybody airborne: no contact
            s.on_ground = np.zeros(len(m), bool)
            return
        self._ground_contact(force_ned, before)

    def _ground_contact(self, force_ned: np.ndarray, before: np.ndarray) -> None:
        """Never below ground; a vehicle that cannot lift off rests level and still (where it
        was: friction holds it against disturbances and wind)."""
        s, p = self.state, self.params
        below = s.pos_ned_m[:, 2] >= 0.0
        lifting = -force_ned[:, 2] > p.mass_kg * GRAVITY_M_S2
        s.pos_ned_m[below, 2] = 0.0
        s.vel_ned_m_s[below, 2] = np.minimum(s.vel_ned_m_s[below, 2], 0.0)
        resting = below & ~lifting
        if resting.any():
            s.pos_ned_m[resting, :2] = before[resting, :2]
            s.vel_ned_m_s[resting] = 0.0
            s.rate_body_rad_s[resting] = 0.0
            s.q_body_to_ned[resting] = rotations.yaw_only(s.q_body_to_ned[resting])
        s.on_ground = resting


# Third column of R(q) as products of q's components gathered in one go:
#   [2 (xz + wy), 2 (yz - wx), 1 - 2 (xx + yy)] = ([xz, yz, xx] + [wy, wx, yy] * [1, -1, 1])
#                                                  * [2, 2, -2] + [0, 0, 1]
_BZ_GATHER = np.array([1, 2, 1, 0, 0, 2, 3, 3, 1, 2, 1, 2])  # (x, y, x, w, w, y) * (z, z, x, y, x, y)
_BZ_SIGN = np.array([1.0, -1.0, 1.0])
_BZ_SCALE = np.array([2.0, 2.0, -2.0])
_BZ_OFFSET = np.array([0.0, 0.0, 1.0])


def _body_z_in_ned(q: np.ndarray) -> np.ndarray:
    """Third column of the body->NED rotation matrix: where the body's down axis points."""
    g = q[:, _BZ_GATHER]
    prod = g[:, :6] * g[:, 6:]
    return (prod[:, :3] + prod[:, 3:] * _BZ_SIGN) * _BZ_SCALE + _BZ_OFFSET
