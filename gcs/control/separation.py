"""Separation guard: safety barrier certificates on the commanded accelerations.

Wang, Ames and Egerstedt, "Safety barrier certificates for collisions-free multirobot systems",
IEEE T-RO 33(3), 2017, for double integrators with drag (the paper's model (2.1)):

    ṗ = v,   v̇ = u − k v

For a pair (i, j) at distance d = |Δp| > D_s, Δp = p_i − p_j, with the closing rate
s = Δpᵀ Δv / d and a braking acceleration α per aircraft (A = 2α for the pair), the pair can
always stop before D_s while

    h_ij = √(2 A (d − D_s)) + s  ≥ 0.

The guard keeps ḣ_ij ≥ −γ h_ij (an extended class-K function, linear here), which is linear in
the pair's inputs:

    −r_ijᵀ (u_i − u_j) ≤ B_ij = γ h + A s / √(2 A (d − D_s)) + (|Δv|² − s²) / d − k s,

A pair inside D_s (commands act an actuation delay late, estimates are noisy: it happens) has no
h of the paper's; there h_ij = s + γ (d − D_s), which meets the paper's at d = D_s and whose
condition asks the pair back out to D_s as a critically damped spring at γ, so the term A s / √…
becomes γ s. (Taken as the paper's with d − D_s clamped to a tiny positive room, it was ±10²
m/s² by the sign of a noisy closing rate: the guard shoved a pair at its 20 m/s² cap one tick
and let it close the next; on the wall clock two leaders came 0.48 m apart so.)

r_ij = Δp / d. Each aircraft takes half of B_ij (the paper's decentralised split for equal α), so
aircraft i alone keeps −r_ijᵀ u_i ≤ B_ij / 2 for every j within range. Its guarded command is
the nearest to its nominal one in that set and in the box |u| ≤ max(u_max, |u_nom|) per axis (the
followers' saturation Υ; a leader's nominal command is never clipped by the guard). Only an
aircraft whose nominal command leaves the set is changed at all: with every pair far apart the
guard is the identity, bit for bit. Each changed aircraft's QP (3 variables, a row per nearby
pair) is solved on its own, as its agent would on its own companion computer (one aircraft's
command never depends on another's nominal command): in closed form, as the projection onto
the one row it breaks or onto the right face of the polyhedron (`gcs.control.nearest_point`),
and by OSQP only when no command within the cap keeps the fence's rows and the pairs' (then
the pairs' rows may be exceeded, at a cost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from gcs.control.barrier import BarrierRows
from gcs.control.geofence import Fence, fence_rows
from gcs.control.nearest_point import nearest_point

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_CLOSE_M = 1e-4  # d − D_s below this is taken as this: the braking term's √ stays finite
_TOLERANCE_M_S2 = 1e-9
_SLACK_WEIGHT = 1e4  # a nominal command this close to a constraint is inside it
# Beyond the box, the rows may push a command this far per axis and no further: about what a
# quadrotor of this class can do at all (g / hover thrust at full thrust is ~19 m/s²). Unbounded,
# conflicting rows on PX4 SIH's estimates asked for 8,559 m/s² and flew the triangle out of its
# geofence (2026-12-16).
FALLBACK_CAP_M_S2 = 20.0


@dataclass(frozen=True)
class GuardParams:
    barrier_m: float  # D_s: the distance the barrier keeps (the objective plus a margin)
    brake_m_s2: float  # α: what each aircraft may spend braking for one pair
    gamma_1_s: float  # γ of ḣ ≥ −γ h
    range_m: float  # pairs further apart are not considered
    drag_1_s: float  # k = K/m
    u_max_m_s2: float  # the box per axis (the followers' saturation Υ)
    separation: bool = True  # False: no pair rows (a flight with the fence's rows only)
    fence: Fence | None = None  # its rows join the pairs' in each aircraft's QP (gcs.control.geofence)


@dataclass(frozen=True)
class GuardResult:
    u_m_s2: F64  # (N, 3) the guarded commands
    delta_m_s2: F64  # (N, 3) what the guard added to the nominal commands
    guarded: NDArray[np.bool_]  # (N,) whose nominal command the guard changed
    infeasible: NDArray[np.bool_]  # (N,) guarded without the box: no command inside it was safe
    min_h_m_s: float  # the smallest barrier value of the tick (inf with no pair in range)


def pair_rows(pos_m: F64, vel_m_s: F64, p: GuardParams) -> BarrierRows:
    """Both halves of every pair's constraint, for pairs within `p.range_m`."""
    i, j = np.triu_indices(len(pos_m), k=1)
    dp = pos_m[i] - pos_m[j]
    dv = vel_m_s[i] - vel_m_s[j]
    d = np.linalg.norm(dp, axis=1)
    near = d < p.range_m
    i, j, dp, dv, d = i[near], j[near], dp[near], dv[near], np.maximum(d[near], 1e-9)
    r = dp / d[:, None]
    s = np.einsum("ij,ij->i", r, dv)
    big_a = 2.0 * p.brake_m_s2
    room = d - p.barrier_m
    outside = room > 0.0
    h = np.where(outside, np.sqrt(2.0 * big_a * np.maximum(room, 0.0)) + s, s + p.gamma_1_s * room)
    brake = np.where(
        outside, big_a * s / np.sqrt(2.0 * big_a * np.maximum(room, _CLOSE_M)), p.gamma_1_s * s
    )
    tangential = (np.einsum("ij,ij->i", dv, dv) - s**2) / d
    b_pair = p.gamma_1_s * h + brake + tangential - p.drag_1_s * s
    half = 0.5 * b_pair
    return BarrierRows(
        agent=np.concatenate([i, j]),
        other=np.concatenate([j, i]),
        a=np.concatenate([-r, r]),
        b=np.concatenate([half, half]),
        h=np.concatenate([h, h]),
    )


def guard_commands(
    pos_m: F64, vel_m_s: F64, u_nom_m_s2: F64, p: GuardParams, solved: int | None = None
) -> GuardResult:
    """The guarded commands of N aircraft (paper frame, one row each). `solved`: only the first
    this many rows are guarded, the others are obstacles (aircraft whose own commands another
    process guards: `gcs agent`); each aircraft's QP has its own rows only, so its command is the
    joint guard's (exactly where one row binds, to the solver's tolerance where several do)."""
    n = len(u_nom_m_s2)
    parts = [pair_rows(pos_m, vel_m_s, p)] if p.separation else []
    if p.fence is not None:
        parts.append(fence_rows(pos_m, vel_m_s, p.fence))
    rows = _joined(parts)
    min_h = float(rows.h.min()) if len(rows.h) else float("inf")
    excess = np.einsum("ij,ij->i", rows.a, u_nom_m_s2[rows.agent]) - rows.b
    guarded = np.zeros(n, dtype=bool)
    guarded[rows.agent[excess > _TOLERANCE_M_S2]] = True
    if solved is not None:
        guarded[solved:] = False
    u = u_nom_m_s2.copy()
    infeasible = np.zeros(n, dtype=bool)
    for i in np.flatnonzero(guarded):
        mine = rows.agent == i
        soft = rows.other[mine] >= 0
        u[i], infeasible[i] = _solve(rows.a[mine], rows.b[mine], soft, u_nom_m_s2[i], p.u_max_m_s2)
    return GuardResult(u, u - u_nom_m_s2, guarded, infeasible, min_h)


def _joined(parts: list[BarrierRows]) -> BarrierRows:
    if len(parts) == 1:
        return parts[0]
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        return BarrierRows(empty, empty, np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    fields = ("agent", "other", "a", "b", "h")
    return BarrierRows(*(np.concatenate([getattr(r, f) for r in parts]) for f in fields))


def _solve(a: F64, b: F64, soft: NDArray[np.bool_], u_nom: F64, u_max: float) -> tuple[F64, bool]:
    """min |u − u_nom|² in one aircraft's half-spaces a u ≤ b and its box. When that set is
    empty, the fence's rows and the pairs' win over the box up to `FALLBACK_CAP_M_S2`, and the
    fence's over the pairs': the pairs' rows (`soft`) may then be exceeded, at a cost 10⁴ times
    a command's. Whatever the rows, the command stays within the cap."""
    m = len(b)
    box = np.maximum(u_max, np.abs(u_nom))
    nearest = _one_row_projection(a, b, u_nom, box)
    if nearest is not None:
        return nearest, False
    g = np.vstack([a, np.eye(3), -np.eye(3)])
    nearest = nearest_point(g, np.r_[b, box, box], u_nom)
    if nearest is not None:
        return nearest, False
    cap = np.maximum(box, FALLBACK_CAP_M_S2)
    nearest = nearest_point(g, np.r_[b, cap, cap], u_nom)
    if nearest is not None or not soft.any():
        return (nearest if nearest is not None else np.clip(u_nom, -cap, cap)), True
    free = np.full(m, -np.inf)
    # one slack per pair row: a u − s ≤ b, s ≥ 0; the fence's rows hard, all within the cap
    k = int(soft.sum())
    slack = sp.csc_matrix((-np.ones(k), (np.flatnonzero(soft), np.arange(k))), shape=(m, k))
    rows = sp.vstack([
        sp.hstack([sp.csc_matrix(a), slack]),
        sp.hstack([sp.csc_matrix((k, 3)), sp.eye(k)]),
        sp.hstack([sp.eye(3), sp.csc_matrix((3, k))]),
    ])  # fmt: skip
    weight = np.r_[np.ones(3), np.full(k, _SLACK_WEIGHT)]
    lower, upper = np.r_[free, np.zeros(k), -cap], np.r_[b, np.full(k, np.inf), cap]
    x, ok = _osqp(np.r_[u_nom, np.zeros(k)], rows.tocsc(), lower, upper, weight)
    return (x[:3] if ok else np.clip(u_nom, -cap, cap)), True


def _one_row_projection(a: F64, b: F64, u_nom: F64, box: F64) -> F64 | None:
    """The QP's solution in closed form when it is the projection onto the one row the nominal
    command breaks (the usual case): that projection, if it keeps every other row and the box;
    None otherwise (`nearest_point` then). Microseconds, against 0.3 ms for that."""
    excess = a @ u_nom - b
    broken = np.flatnonzero(excess > _TOLERANCE_M_S2)
    if len(broken) != 1:
        return None
    r = a[broken[0]]
    if float(r @ r) < _TOLERANCE_M_S2:  # two aircraft at one point: the row has no direction
        return None
    u = u_nom - (excess[broken[0]] / float(r @ r)) * r
    if (a @ u - b <= _TOLERANCE_M_S2).all() and (np.abs(u) <= box + _TOLERANCE_M_S2).all():
        return u
    return None


def _osqp(
    target: F64, a: sp.csc_matrix, lower: F64, upper: F64, weight: F64 | None = None
) -> tuple[F64, bool]:
    """min Σ w (x − target)² s.t. lower ≤ a x ≤ upper (w = 1 unless given)."""
    w = np.ones(len(target)) if weight is None else weight
    solver = osqp.OSQP()
    solver.setup(sp.diags(w, format="csc"), -w * target, a, lower, upper, verbose=False,
                 eps_abs=1e-8, eps_rel=1e-8, polishing=True, max_iter=20000)  # fmt: skip
    res = solver.solve(raise_error=False)
    ok = res.info.status in ("solved", "solved inaccurate")
    return (np.asarray(res.x, dtype=np.float64) if ok else target.copy()), ok
