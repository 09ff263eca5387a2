"""Where each aircraft lands: below itself, unless that puts it on top of another.

PX4 lands straight down from where NAV_LAND finds it. A formation with aircraft stacked above
each other (the triangle flies in a vertical plane: l1 is 1 m above l0) would then land one on
the other. So, lowest first, each aircraft keeps the ground spot below it when that spot is at
least `clearance_m` from every spot already taken, and otherwise takes the nearest free spot
(16 directions, radii in steps of a quarter clearance), to be reached sideways at its own
height before it descends. Pure and deterministic.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
_DIRECTIONS = np.stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)], axis=1)
_RADII_STEPS = np.arange(1, 13) / 4.0  # 0.25 .. 3 clearances


def landing_spots(pos_ned_m: F64, clearance_m: float, fixed: NDArray[np.bool_] | None = None) -> F64:
    """(N, 2) ground spots (north, east) for aircraft at `pos_ned_m` (N, 3): every two at
    least `clearance_m` apart where that can be found. `fixed`: aircraft that keep their spot
    whatever (already landing, or on the ground); they are placed first."""
    n = len(pos_ned_m)
    fixed = np.zeros(n, dtype=bool) if fixed is None else fixed
    here = pos_ned_m[:, :2].astype(np.float64)
    spots = here.copy()
    taken: list[int] = list(np.flatnonzero(fixed))
    # down is positive: the lowest aircraft has the largest down
    for i in sorted(np.flatnonzero(~fixed), key=lambda k: (-pos_ned_m[k, 2], k)):
        if taken and np.linalg.norm(spots[taken] - here[i], axis=1).min() < clearance_m:
            spots[i] = _nearest_free(here[i], spots[taken], clearance_m)
        taken.append(i)
    return spots


def _nearest_free(at: F64, taken: F64, clearance_m: float) -> F64:
    for r in _RADII_STEPS * clearance_m:
        candidates = at + r * _DIRECTIONS
        gap = np.linalg.norm(candidates[:, None, :] - taken[None, :, :], axis=2).min(axis=1)
        if (gap >= clearance_m).any():
            return candidates[int(np.argmax(gap >= clearance_m))]
    return at  # crowded beyond three clearances: land below, as PX4 would
