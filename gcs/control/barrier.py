"""Barrier rows: the linear constraints each aircraft's guarded command must keep."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class BarrierRows:
    """One half-space a_k ᵀ u_{agent_k} ≤ b_k per row: an aircraft and a pair (the other
    aircraft) or a fence boundary (other = −1)."""

    agent: I64
    other: I64
    a: F64  # (M, 3)
    b: F64  # (M,)
    h: F64  # (M,) the barrier's value
