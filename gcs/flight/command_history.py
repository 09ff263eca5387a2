"""The commands the fleet sent in the last seconds: what the prediction and disturbance stages
need to know is still on its way to, or acting on, each airframe."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


class CommandHistory:
    """One row per agent (zero for an agent that sent nothing then), oldest first, kept back to
    the one command in force `keep_s` ago."""

    def __init__(self, names: tuple[str, ...], keep_s: float) -> None:
        self.index = {n: i for i, n in enumerate(names)}
        self._keep_s = keep_s
        self._sent: deque[float] = deque()
        self._u: deque[F64] = deque()

    def __bool__(self) -> bool:
        return bool(self._sent)

    def record(self, sent_s: float, u_m_s2: dict[str, F64]) -> None:
        row = np.zeros((len(self.index), 3))
        for name, u in u_m_s2.items():
            row[self.index[name]] = u
        self._sent.append(sent_s)
        self._u.append(row)
        while len(self._sent) > 1 and self._sent[1] <= sent_s - self._keep_s:
            self._sent.popleft()
            self._u.popleft()

    def sent_s(self) -> F64:
        return np.array(self._sent)

    def commands(self, rows: list[int]) -> F64:
        """(K, len(rows), 3): the commands of those agents, oldest first."""
        return np.stack(self._u)[:, rows]

    def in_force(self, plant_t_s: float, delay_s: F64) -> F64:
        """Per axis, every agent's command acting at plant time t: the last one sent by t − D."""
        out = np.zeros((len(self.index), 3))
        if not self._sent:
            return out
        sent = self.sent_s()
        for axis, delay in enumerate(delay_s):
            k = int(np.searchsorted(sent, plant_t_s - delay, side="right")) - 1
            if k >= 0:
                out[:, axis] = self._u[k][:, axis]
        return out
