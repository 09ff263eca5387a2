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

r_ij = Δp / d. Each aircraft takes half of B_ij (the paper's decentralised split for equal α), so
aircraft i alone keeps −r_ijᵀ u_i ≤ B_ij / 2 for every j within range. Its guarded command is
the nearest to its nominal one in that set and in the box |u| ≤ max(u_max, |u_nom|) per axis (the
followers' saturation Υ; a leader's nominal command is never clipped by the guard). Only an
aircraft whose nominal command leaves the set is changed at all: with every pair far apart the
guard is the identity, bit for bit. Each changed aircraft's QP (3 variables, a row per nearby
pair) is solved by OSQP on its own, as its agent would on its own companion computer: one
aircraft's command never depends on another's nominal command.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
_CLOSE_M = 1e-4  # d − D_s below this is taken as this: the braking term's √ stays finite
_TOLERANCE_M_S2 = 1e-9  # a nominal command this close to a constraint is inside it


@dataclass(frozen=True)
class GuardParams:
    barrier_m: float  # D_s: the distance the barrier keeps (the objective plus a margin)
    brake_m_s2: float  # α: what each aircraft may spend braking for one pair
    gamma_1_s: float  # γ of ḣ ≥ −γ h
    range_m: float  # pairs further apart are not considered
    drag_1_s: float  # k = K/m
    u_max_m_s2: float  # the box per axis (the followers' saturation Υ)


@dataclass(frozen=True)
class PairRows:
    """One half-space a_k ᵀ u_{agent_k} ≤ b_k per aircraft and pair within range."""

    agent: I64
    other: I64
    a: F64  # (M, 3)
    b: F64  # (M,)
    h: F64  # (M,) the pair's barrier value


@dataclass(frozen=True)
class GuardResult:
    u_m_s2: F64  # (N, 3) the guarded commands
    delta_m_s2: F64  # (N, 3) what the guard added to the nominal commands
    guarded: NDArray[np.bool_]  # (N,) whose nominal command the guard changed
    infeasible: NDArray[np.bool_]  # (N,) guarded without the box: no command inside it was safe
    min_h_m_s: float  # the smallest barrier value of the tick (inf with no pair in range)


def pair_rows(pos_m: F64, vel_m_s: F64, p: GuardParams) -> PairRows:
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
    room = np.maximum(d - p.barrier_m, 0.0)
    h = np.sqrt(2.0 * big_a * room) + s
    brake = big_a * s / np.sqrt(2.0 * big_a * np.maximum(room, _CLOSE_M))
    tangential = (np.einsum("ij,ij->i", dv, dv) - s**2) / d
    b_pair = p.gamma_1_s * h + brake + tangential - p.drag_1_s * s
    half = 0.5 * b_pair
    return PairRows(
        agent=np.concatenate([i, j]),
        other=np.concatenate([j, i]),
        a=np.concatenate([-r, r]),
        b=np.concatenate([half, half]),
        h=np.concatenate([h, h]),
    )


def guard_commands(pos_m: F64, vel_m_s: F64, u_nom_m_s2: F64, p: GuardParams) -> GuardResult:
    """The guarded commands of N aircraft (paper frame, one row each)."""
    n = len(u_nom_m_s2)
    rows = pair_rows(pos_m, vel_m_s, p)
    min_h = float(rows.h.min()) if len(rows.h) else float("inf")
    excess = np.einsum("ij,ij->i", rows.a, u_nom_m_s2[rows.agent]) - rows.b
    guarded = np.zeros(n, dtype=bool)
    guarded[rows.agent[excess > _TOLERANCE_M_S2]] = True
    u = u_nom_m_s2.copy()
    infeasible = np.zeros(n, dtype=bool)
    for i in np.flatnonzero(guarded):
        mine = rows.agent == i
        u[i], infeasible[i] = _solve(rows.a[mine], rows.b[mine], u_nom_m_s2[i], p.u_max_m_s2)
    return GuardResult(u, u - u_nom_m_s2, guarded, infeasible, min_h)


def _solve(a: F64, b: F64, u_nom: F64, u_max: float) -> tuple[F64, bool]:
    """min |u − u_nom|² in one aircraft's half-spaces a u ≤ b and its box."""
    half = sp.csc_matrix(a)
    box = np.maximum(u_max, np.abs(u_nom))
    x, ok = _osqp(u_nom, sp.vstack([half, sp.eye(3)], format="csc"), np.r_[np.full(len(b), -np.inf), -box],
                  np.r_[b, box])  # fmt: skip
    if ok:
        return x, False
    # braking for every pair needs more than the box: the pairs come first
    x, _ = _osqp(u_nom, half, np.full(len(b), -np.inf), b)
    return x, True


def _osqp(u_nom: F64, a: sp.csc_matrix, lower: F64, upper: F64) -> tuple[F64, bool]:
    solver = osqp.OSQP()
    solver.setup(sp.eye(len(u_nom), format="csc"), -u_nom, a, lower, upper, verbose=False,
                 eps_abs=1e-8, eps_rel=1e-8, polishing=True, max_iter=20000)  # fmt: skip
    res = solver.solve(raise_error=False)
    ok = res.info.status in ("solved", "solved inaccurate")
    return (np.asarray(res.x, dtype=np.float64) if ok else u_nom.copy()), ok
