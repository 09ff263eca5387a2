"""The separation guard for the phases the autopilot flies to a point (to the start point,
holding it, moving aside before landing): a velocity-space barrier filter.

In those phases the ground station sends position setpoints and PX4's position controller flies
them, so there is no acceleration command to filter (gcs.control.separation filters the
mission's). Here each such aircraft's velocity toward its point, v_nom = k_p (p* − p) capped at
`speed_max_m_s`, is what the autopilot is taken to fly, and the single-integrator safety barrier
certificates of Wang, Ames and Egerstedt (IEEE T-RO 2017, Section IV) keep every pair at least
`barrier_m` apart: with d_ij = |p_i − p_j| and n_ij = (p_i − p_j) / d_ij,

    n_ij · (v_i − v_j) ≥ −γ (d_ij − D_s).

The autopilot does not fly a velocity at once: PX4 answers a velocity setpoint like a first-order
lag of time constant τ (`response_s`; docs/px4-conformance.md, the velocity rows). So the rows
are those of a high-order barrier (Xiao and Belta, CDC 2019) for that lag: with ψ = ḣ + γ h and
ψ' + ψ/τ ≥ 0, and the lag v' = (u − v)/τ, the row on the command u is the one above with h
replaced by the distance one time constant ahead at the measured velocities,

    h_τ = d_ij − D_s + τ n_ij · (v_i − v_j),

(dropping ḣ's part from the pair's turning, which only helps), so an aircraft closing fast is
told to slow down while there is still room to. τ = 0 gives the single-integrator rows.

Two guarded aircraft share a pair's row, each n_ij · u_i ≥ −γ h_τ / 2 (no need for the other's
command); an aircraft flown otherwise (taking off, landing, in the mission) is kept clear of with
its measured velocity, n_ij · u_i ≥ n_ij · v_j − γ h_τ. Where v_nom and
the measured velocity keep every row, nothing changes: the position setpoint flies. Otherwise the
aircraft flies the velocity nearest v_nom that keeps them (gcs.control.nearest_point), inside a
box of ±speed_max_m_s per axis.

Two aircraft flying straight at each other would stop face to face: the projection takes away
all of v_nom. So a blocked aircraft also moves sideways, to its right about the pair's line
(horizontal: n × down in NED), by the closing speed it was denied; both turn right and pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.control.nearest_point import nearest_point

F64 = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
_DOWN_NED = np.array([0.0, 0.0, 1.0])
_KEPT = 1e-9  # m/s: a row kept to within this is kept


@dataclass(frozen=True)
class TransitParams:
    barrier_m: float  # D_s: the mission's min_separation_m plus its margin
    gamma_1_s: float  # γ
    range_m: float  # pairs farther apart than this are left alone
    kp_1_s: float = 1.0  # v_nom's gain (PX4's MPC_XY_P is 0.95, MPC_Z_P 1.0)
    speed_max_m_s: float = 1.0  # v_nom's cap and the box: transit is slow, the formation waits
    response_s: float = 0.5  # τ: the mission's `[safety] transit_response_s`


@dataclass(frozen=True)
class TransitResult:
    vel_m_s: F64  # (N, 3) velocity to fly where `changed`; v_nom elsewhere (not sent)
    nominal_m_s: F64  # (N, 3) v_nom
    changed: BoolArray  # (N,) the aircraft flies vel_m_s, not its position setpoint
    infeasible: BoolArray  # (N,) no velocity in the box kept every row: it was told to stop


def transit_velocities(
    params: TransitParams, pos_m: F64, vel_m_s: F64, target_m: F64, guarded: BoolArray
) -> TransitResult:
    """Every aircraft's position and measured velocity (N, 3, one frame); `target_m` the
    guarded ones' points (other rows unused); `guarded` those flying to a point."""
    n = len(pos_m)
    err = target_m - pos_m
    v_nom = params.kp_1_s * err
    speed = np.linalg.norm(v_nom, axis=1, keepdims=True)
    cap = params.speed_max_m_s
    v_nom = np.where(speed > cap, v_nom * cap / np.maximum(speed, 1e-12), v_nom)
    out, changed, infeasible = v_nom.copy(), np.zeros(n, bool), np.zeros(n, bool)
    rel = pos_m[:, None, :] - pos_m[None, :, :]  # (N, N, 3): p_i − p_j
    dist = np.linalg.norm(rel, axis=2)
    near = (dist < params.range_m) & ~np.eye(n, dtype=bool)
    for i in np.flatnonzero(guarded):
        js = np.flatnonzero(near[i])
        if len(js) == 0:
            continue
        normals = rel[i, js] / np.maximum(dist[i, js], 1e-9)[:, None]
        opening = np.einsum("kj,kj->k", normals, vel_m_s[i] - vel_m_s[js])
        room = params.gamma_1_s * (dist[i, js] - params.barrier_m + params.response_s * opening)
        shared = guarded[js]
        floor = np.where(shared, -room / 2.0, np.einsum("kj,kj->k", normals, vel_m_s[js]) - room)
        # rows g v ≤ h with g = −n, h = −floor
        kept_nominal = normals @ v_nom[i] >= floor - _KEPT
        kept_measured = normals @ vel_m_s[i] >= floor - _KEPT
        if kept_nominal.all() and kept_measured.all():
            continue
        changed[i] = True
        worst = int(np.argmin(normals @ v_nom[i] - floor))
        denied = max(0.0, float(floor[worst] - normals[worst] @ v_nom[i]))
        aside = np.cross(normals[worst], _DOWN_NED)  # heading −n, turned right
        norm_aside = np.linalg.norm(aside)
        wish = v_nom[i] + (denied * aside / norm_aside if norm_aside > 1e-6 else 0.0)
        g = np.vstack([-normals, np.eye(3), -np.eye(3)])
        h = np.concatenate([-floor, np.full(6, params.speed_max_m_s)])
        found = nearest_point(g, h, wish)
        if found is None:
            infeasible[i] = True
            found = np.zeros(3)
        out[i] = found
    return TransitResult(out, v_nom, changed, infeasible)
