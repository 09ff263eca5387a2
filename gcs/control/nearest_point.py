"""The nearest point of a polyhedron in three dimensions, exactly: the separation guard's QP.

    min |u − u₀|²   s.t.   G u ≤ h        (u ∈ ℝ³, a handful of rows)

The solution is the projection of u₀ onto the face of {G u ≤ h} whose normal cone holds u₀ − u,
and in ℝ³ that cone is spanned by at most three linearly independent active rows (Carathéodory).
So it is the projection onto the intersection of some 1, 2 or 3 rows' planes,

    u = u₀ − G_Sᵀ λ,   G_S G_Sᵀ λ = G_S u₀ − h_S,

that keeps every row (primal feasible) with λ ≥ 0 (dual feasible): the KKT conditions of a
strictly convex problem, so any such candidate is the unique optimum. Every subset of at most
three rows that holds a row u₀ breaks is tried at once, as a batch of small solves: about
0.3 ms in numpy for ten rows and the box, against 1.6 ms for an OSQP set-up and solve of the
same problem (2026-12-17, this machine), and with no iteration tolerance: exact to rounding.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

_INDEPENDENT = 1e-10  # a subset's Gram determinant relative to its diagonal's product, at least
_TOLERANCE = 1e-9  # a row kept, a multiplier non-negative, to this


def nearest_point(g: F64, h: F64, u0: F64) -> F64 | None:
    """The point of {u : g u ≤ h} nearest to u0; None when that set is empty."""
    broken = (g @ u0 - h) > _TOLERANCE
    if not broken.any():
        return u0.copy()
    for size in (1, 2, 3):
        subsets = _subsets(len(h), size)
        # The active rows include a row u0 breaks: were all kept by u0, (u0 − u)ᵀ(u0 − u) =
        # Σ λ (g u0 − h) ≤ 0, so u = u0.
        found = _projections(g, h, u0, subsets[broken[subsets].any(axis=1)])
        if found is not None:
            return found
    return None


def _projections(g: F64, h: F64, u0: F64, subsets: NDArray[np.int64]) -> F64 | None:
    if len(subsets) == 0:
        return None
    gs, hs = g[subsets], h[subsets]  # (c, k, 3), (c, k)
    gram = gs @ gs.transpose(0, 2, 1)  # (c, k, k)
    scale = np.prod(np.diagonal(gram, axis1=1, axis2=2), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # a singular Gram's LU: det 0, as meant
        independent = np.abs(np.linalg.det(gram)) > _INDEPENDENT * scale
    if not independent.any():
        return None
    gs, hs, gram = gs[independent], hs[independent], gram[independent]
    excess = np.einsum("ckj,j->ck", gs, u0) - hs
    lam = np.linalg.solve(gram, excess[..., None])[..., 0]  # (c, k)
    u = u0 - np.einsum("ckj,ck->cj", gs, lam)  # (c, 3)
    kkt = (lam >= -_TOLERANCE).all(axis=1) & ((u @ g.T - h) <= _TOLERANCE).all(axis=1)
    if not kkt.any():
        return None
    candidates = u[kkt]  # all the one optimum, up to rounding; the nearest is taken
    return candidates[np.argmin(((candidates - u0) ** 2).sum(axis=1))]


@lru_cache(maxsize=64)
def _subsets(n: int, size: int) -> NDArray[np.int64]:
    return np.array(list(combinations(range(n), size)), dtype=np.int64).reshape(-1, size)
