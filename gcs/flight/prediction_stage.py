"""The prediction stage of the formation tick: each agent's state when its command takes effect.

Between the agents' own kinematics and their laws (docs/architecture.md, "What sits between the
law and the link"): the kinematics every agent measured are carried forward over the actuation
delay by `gcs.control.prediction`, from the commands each agent sent in the last horizon; the
agents publish and act on the predicted states. Switched off (`Prediction.enabled = false` or
`gcs fly --no-prediction`), the stage is absent and the laws see the measurements.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics
from gcs.control.prediction import predict, window_weights
from gcs.mission.model import Prediction

F64 = NDArray[np.float64]


class StatePredictor:
    """Keeps the fleet's recent commands (zero for an agent that sent none then) and predicts."""

    def __init__(self, names: tuple[str, ...], config: Prediction, drag_1_s: float) -> None:
        self._index = {n: i for i, n in enumerate(names)}
        self._horizon = np.asarray(config.horizon_paper_s, dtype=np.float64)
        self._keep_s = float(self._horizon.max())
        self._drag = drag_1_s
        self._sent: deque[float] = deque()
        self._u: deque[F64] = deque()

    def predict(self, own: dict[str, Kinematics], now_s: float) -> dict[str, Kinematics]:
        if not own or not self._sent:
            return own
        names = list(own)
        rows = [self._index[n] for n in names]
        weights = window_weights(np.array(self._sent), now_s, self._horizon, self._drag)
        u_hist = np.stack(self._u)[:, rows]
        pos = np.stack([own[n].pos_m for n in names])
        vel = np.stack([own[n].vel_m_s for n in names])
        p_hat, v_hat = predict(pos, vel, u_hist, weights)
        return {n: Kinematics(p_hat[i], v_hat[i]) for i, n in enumerate(names)}

    def record(self, sent_s: float, u_m_s2: dict[str, F64]) -> None:
        """This tick's commands, about to be sent; forgets what no longer reaches the window."""
        row = np.zeros((len(self._index), 3))
        for name, u in u_m_s2.items():
            row[self._index[name]] = u
        self._sent.append(sent_s)
        self._u.append(row)
        # keep the one command that is in force at the window's start (sent before now - D)
        while len(self._sent) > 1 and self._sent[1] <= sent_s - self._keep_s:
            self._sent.popleft()
            self._u.popleft()
