"""The prediction stage of the formation tick: each agent's state when its command takes effect.

Between the agents' own kinematics and their laws (docs/architecture.md, "What sits between the
law and the link"): the kinematics every agent measured are carried forward over the actuation
delay by `gcs.control.prediction`, from the commands each agent sent in the last horizon; the
agents publish and act on the predicted states. Switched off (`Prediction.enabled = false` or
`gcs fly --no-prediction`), the stage is absent and the laws see the measurements.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics
from gcs.control.prediction import predict, window_weights
from gcs.flight.command_history import CommandHistory
from gcs.mission.model import Prediction

F64 = NDArray[np.float64]


class StatePredictor:
    """Keeps the fleet's recent commands (`CommandHistory`) and predicts from them."""

    def __init__(self, names: tuple[str, ...], config: Prediction, drag_1_s: float) -> None:
        self._horizon = np.asarray(config.horizon_paper_s, dtype=np.float64)
        self._drag = drag_1_s
        self._history = CommandHistory(names, float(self._horizon.max()))

    def predict(self, own: dict[str, Kinematics], now_s: float) -> dict[str, Kinematics]:
        if not own or not self._history:
            return own
        names = list(own)
        weights = window_weights(self._history.sent_s(), now_s, self._horizon, self._drag)
        u_hist = self._history.commands([self._history.index[n] for n in names])
        pos = np.stack([own[n].pos_m for n in names])
        vel = np.stack([own[n].vel_m_s for n in names])
        p_hat, v_hat = predict(pos, vel, u_hist, weights)
        return {n: Kinematics(p_hat[i], v_hat[i]) for i, n in enumerate(names)}

    def record(self, sent_s: float, u_m_s2: dict[str, F64]) -> None:
        """This tick's commands, about to be sent."""
        self._history.record(sent_s, u_m_s2)
