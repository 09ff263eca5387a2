"""Accumulates the full loop's samples, one per control tick, into a `Trace`.

An aircraft without a sample in a tick (lost, or not flying) is NaN there, so the metrics
(which are NaN-aware) measure the rest of the fleet for the whole flight.
"""

from __future__ import annotations

import numpy as np

from gcs.analysis.trace import Trace
from gcs.control.hierarchy import Hierarchy
from gcs.flight.formation_step import TickResult

_NAN3 = np.full(3, np.nan)


class TraceBuilder:
    def __init__(self, l0: str, hierarchy: Hierarchy) -> None:
        self._l0 = l0
        self._leaders = hierarchy.leader_names
        self._followers = hierarchy.follower_names
        self._rows: list[tuple] = []
        self.incomplete = 0

    def add(self, t_s: float, tick: TickResult) -> None:
        names = (self._l0, *self._leaders, *self._followers)
        where = tick.kinematics  # measured, not predicted: where the aircraft were
        if not any(n in where and n in tick.outputs for n in names):
            return
        if not all(n in where and n in tick.outputs for n in names):
            self.incomplete += 1

        def pos(n: str) -> np.ndarray:
            return where[n].pos_m if n in where and n in tick.outputs else _NAN3

        def vel(n: str) -> np.ndarray:
            return where[n].vel_m_s if n in where and n in tick.outputs else _NAN3

        def u(n: str) -> np.ndarray:
            return tick.outputs[n].u_m_s2 if n in tick.outputs else _NAN3

        def beta(n: str) -> float:
            return tick.outputs[n].internals["beta"] if n in tick.outputs else np.nan

        self._rows.append(
            (
                t_s, pos(self._l0), vel(self._l0), u(self._l0),
                [pos(n) for n in self._leaders], [vel(n) for n in self._leaders],
                [u(n) for n in self._leaders],
                [pos(n) for n in self._followers], [vel(n) for n in self._followers],
                [u(n) for n in self._followers], [beta(n) for n in self._followers],
            )
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self._rows)

    def build(self) -> Trace:
        cols = list(zip(*self._rows, strict=True))
        arrays = [np.asarray(c, dtype=np.float64) for c in cols]
        n = len(self._followers)
        for k in (7, 8, 9):
            arrays[k] = arrays[k].reshape(len(self._rows), n, 3)
        arrays[10] = arrays[10].reshape(len(self._rows), n)
        return Trace(*arrays)
