"""Accumulates the full loop's samples, one per control tick, into a `Trace`."""

from __future__ import annotations

import numpy as np

from gcs.analysis.trace import Trace
from gcs.control.hierarchy import Hierarchy
from gcs.flight.formation_step import TickResult


class TraceBuilder:
    def __init__(self, l0: str, hierarchy: Hierarchy) -> None:
        self._l0 = l0
        self._leaders = hierarchy.leader_names
        self._followers = hierarchy.follower_names
        self._rows: list[tuple] = []
        self.incomplete = 0

    def add(self, t_s: float, tick: TickResult, agents: dict) -> None:
        names = (self._l0, *self._leaders, *self._followers)
        if not all(n in tick.own and n in tick.outputs for n in names):
            self.incomplete += 1
            return  # a vehicle is missing (lost): metrics use complete ticks only
        own, out = tick.own, tick.outputs
        self._rows.append(
            (
                t_s,
                own[self._l0].pos_m, own[self._l0].vel_m_s, out[self._l0].u_m_s2,
                [own[n].pos_m for n in self._leaders], [own[n].vel_m_s for n in self._leaders],
                [out[n].u_m_s2 for n in self._leaders],
                [own[n].pos_m for n in self._followers], [own[n].vel_m_s for n in self._followers],
                [out[n].u_m_s2 for n in self._followers],
                [out[n].internals["beta"] for n in self._followers],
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
