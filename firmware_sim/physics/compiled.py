"""The rigid-body step of `rigid_body.py` as one compiled loop over the vehicles (numba).

Same equations, same order of operations, written per vehicle in scalars: where the numpy step
pays ~90 numpy calls a step whatever the fleet's size (each a few microseconds of dispatch on
arrays of a few rows), this pays one call. The numpy step stays the reference (it is checked bit
for bit against the textbook formulas); this one is held to it within float tolerance over mixed
fleets and long flights (tests/firmware_sim/test_sim_physics_compiled.py): a product summed in
another order may differ in the last bit, so the two agree to ~1e-12, not bitwise.

Compiled on first use and cached on disk next to this file (numba's `cache=True`): the first
process on a fresh checkout pays the compilation (`compile_seconds` says how long), later ones
load it. `warm_up()` does it before a flight so that it never falls inside one.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from firmware_sim.physics.disturbance import paper_disturbance_ned_m_s2
from firmware_sim.physics.rigid_body import GRAVITY_M_S2, RATE_LOOP_TAU_S
from firmware_sim.physics.state import ActuatorCommands, FleetState, PhysicalParams

_SMALLEST = 5e-324  # as rotations._SMALLEST: max(angle, it) only differs at angle 0
_NO_DISTURBANCE = np.zeros(3)


@njit(cache=True, nogil=True)
def _hamilton(pw, px, py, pz, qw, qx, qy, qz):  # type: ignore[no-untyped-def]
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


@njit(cache=True, nogil=True)
def _step_kernel(  # type: ignore[no-untyped-def]
    pos, vel, q, rate, thrust_n, on_ground,  # state, updated in place
    q_sp, rate_ff, att_enabled, thrust_sp, motors_on,  # commands
    mass, drag, hover, tau, att_p, max_rate, wind, disturbed, first_order,  # params
    d_ned, dt,
):  # fmt: skip
    r = np.empty(3)
    for i in range(pos.shape[0]):
        # --- attitude: PX4's P loop plus the rate loop's lag, or the first-order model
        ew, ex, ey, ez = _hamilton(q[i, 0], -q[i, 1], -q[i, 2], -q[i, 3],
                                   q_sp[i, 0], q_sp[i, 1], q_sp[i, 2], q_sp[i, 3])  # fmt: skip
        if ew < 0.0:
            ew, ex, ey, ez = -ew, -ex, -ey, -ez
        err = (ex, ey, ez)
        for a in range(3):
            gain = 2.0 * att_p[i, a] if att_enabled[i] else 0.0
            sp = err[a] * gain + rate_ff[i, a]
            sp = min(max(sp, -max_rate[i, a]), max_rate[i, a])
            r[a] = rate[i, a] + (sp - rate[i, a]) * (dt / RATE_LOOP_TAU_S)
        if first_order[i]:
            if att_enabled[i]:
                sin_half = math.sqrt(ex * ex + ey * ey + ez * ez)
                angle = 2.0 * math.atan2(sin_half, ew)
                scale = 2.0 if sin_half < 1e-8 else angle / sin_half
                frac = 1.0 - math.exp(-dt / tau[i])
                for a in range(3):
                    r[a] = err[a] * scale * frac / dt
            else:
                for a in range(3):
                    r[a] = rate_ff[i, a]
        rx, ry, rz = r[0] * dt, r[1] * dt, r[2] * dt
        turn = math.sqrt(rx * rx + ry * ry + rz * rz)
        half = 0.5 * turn
        s = math.sin(half) / max(turn, _SMALLEST)
        nw, nx, ny, nz = _hamilton(q[i, 0], q[i, 1], q[i, 2], q[i, 3], math.cos(half), rx * s, ry * s, rz * s)
        norm = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        q[i, 0], q[i, 1], q[i, 2], q[i, 3] = nw / norm, nx / norm, ny / norm, nz / norm
        rate[i, 0], rate[i, 1], rate[i, 2] = r[0], r[1], r[2]

        # --- translation, equation (2.1), semi-implicit
        w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        thrust01 = min(max(thrust_sp[i], 0.0), 1.0) if motors_on[i] else 0.0
        thrust_n[i] = thrust01 * mass[i] * GRAVITY_M_S2 / hover[i]
        body_z = ((x * z + w * y) * 2.0, (y * z - w * x) * 2.0, (x * x + y * y) * -2.0 + 1.0)
        gravity = (0.0, 0.0, GRAVITY_M_S2)
        for a in range(3):
            force = body_z[a] * -thrust_n[i]
            acc = force / mass[i] - (drag[i] / mass[i]) * (vel[i, a] - wind[i, a])
            acc += gravity[a]
            if disturbed[i]:
                acc += d_ned[a]
            vel[i, a] = vel[i, a] + acc * dt
        # ground contact needs the step's start position and force: done in the same pass
        before_n, before_e = pos[i, 0], pos[i, 1]
        for a in range(3):
            pos[i, a] = pos[i, a] + vel[i, a] * dt
        on_ground[i] = False
        if pos[i, 2] >= 0.0:  # never below ground; resting where it was if it cannot lift off
            pos[i, 2] = 0.0
            vel[i, 2] = min(vel[i, 2], 0.0)
            lifting = -(body_z[2] * -thrust_n[i]) > mass[i] * GRAVITY_M_S2
            if not lifting:
                pos[i, 0], pos[i, 1] = before_n, before_e
                vel[i, 0], vel[i, 1], vel[i, 2] = 0.0, 0.0, 0.0
                rate[i, 0], rate[i, 1], rate[i, 2] = 0.0, 0.0, 0.0
                yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
                q[i, 0], q[i, 1], q[i, 2], q[i, 3] = math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)
                on_ground[i] = True


class CompiledRigidBodyPhysics:
    """The Physics protocol, `RigidBodyPhysics`'s step compiled; the same state and params."""

    def __init__(self, state: FleetState, params: PhysicalParams, first_order: np.ndarray):
        self.state = state
        self.params = params
        self.first_order = np.asarray(first_order, bool)

    def step(self, commands: ActuatorCommands, t_s: float, dt_s: float) -> None:
        s, p, c = self.state, self.params, commands
        disturbance = paper_disturbance_ned_m_s2(t_s) if p.paper_disturbance.any() else _NO_DISTURBANCE
        _step_kernel(
            s.pos_ned_m, s.vel_ned_m_s, s.q_body_to_ned, s.rate_body_rad_s, s.thrust_n, s.on_ground,
            c.q_sp, c.rate_ff_body_rad_s, c.attitude_enabled, c.thrust_sp, c.motors_on,
            p.mass_kg, p.drag_n_s_m, p.hover_thrust, p.attitude_tau_s, p.att_p, p.max_rate_rad_s,
            p.wind_ned_m_s, p.paper_disturbance, self.first_order, disturbance, dt_s,
        )  # fmt: skip


def warm_up() -> float:
    """Compile (or load from the cache) the kernel on a one-vehicle fleet; the seconds it took."""
    start = time.perf_counter()
    state = FleetState.at_rest(np.zeros((1, 3)), np.zeros(1))
    params = PhysicalParams(
        np.ones(1), np.zeros(1), np.full(1, 0.5), np.full(1, 0.1), np.ones((1, 3)), np.ones((1, 3)),
        np.zeros((1, 3)), np.zeros(1, bool),
    )  # fmt: skip
    CompiledRigidBodyPhysics(state, params, np.zeros(1, bool)).step(ActuatorCommands.idle(1), 0.0, 0.0025)
    return time.perf_counter() - start
