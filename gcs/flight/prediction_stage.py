"""The prediction stage of the formation tick: each agent's state when its command takes effect.

Between the agents' own kinematics and their laws (docs/architecture.md, "What sits between the
law and the link"): the kinematics every agent measured are carried forward over the actuation
delay by `gcs.control.prediction`, from the commands each agent sent in the last horizon; the
agents publish and act on the predicted states. Each measurement is carried from when it was
taken (its age on the ground station's clock, `Vehicle.sample_age_s`) when the mission's
`[prediction] latency` is on, so link latency is predicted over as the actuation delay is.
Switched off (`Prediction.enabled = false` or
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
        self._max_age_s = config.max_sample_age_s if config.latency else 0.0
        self._align_max_s = config.max_sample_age_s  # the figures of merit's, with or without
        self._history = CommandHistory(names, float(self._horizon.max()) + 2 * self._align_max_s)

    def predict(
        self,
        own: dict[str, Kinematics],
        now_s: float,
        sample_age_s: dict[str, float] | None = None,
        uplink_s: dict[str, float] | None = None,
    ) -> dict[str, Kinematics]:
        """`sample_age_s`: how old each measurement is; `uplink_s`: how long each agent's
        commands take to reach its vehicle (both from the link's clock sync)."""
        if not own or not self._history:
            return own
        names = list(own)
        ages, horizon = None, self._horizon
        if self._max_age_s > 0 and sample_age_s:
            ages = np.minimum([sample_age_s.get(n, 0.0) for n in names], self._max_age_s)
            if uplink_s:
                up = np.minimum([uplink_s.get(n, 0.0) for n in names], self._max_age_s)
                horizon = self._horizon[None, :] + up[:, None]
        return self._carry(own, names, now_s, horizon, ages)

    def to_tick(
        self, own: dict[str, Kinematics], now_s: float, sample_age_s: dict[str, float]
    ) -> dict[str, Kinematics]:
        """Each measurement carried from when it was taken to now (no actuation horizon): where
        the aircraft are at this tick, for the figures of merit, which compare aircraft at one
        instant (a sample lost on the link leaves an aircraft's latest one a period or more old)."""
        if not own or not self._history or self._align_max_s <= 0:
            return own
        names = list(own)
        ages = np.minimum([sample_age_s.get(n, 0.0) for n in names], self._align_max_s)
        if not ages.any():
            return own
        return self._carry(own, names, now_s, np.zeros(3), ages)

    def _carry(
        self, own: dict[str, Kinematics], names: list[str], now_s: float, horizon: F64, ages: F64 | None
    ) -> dict[str, Kinematics]:
        weights = window_weights(self._history.sent_s(), now_s, horizon, self._drag, ages)
        u_hist = self._history.commands([self._history.index[n] for n in names])
        pos = np.stack([own[n].pos_m for n in names])
        vel = np.stack([own[n].vel_m_s for n in names])
        p_hat, v_hat = predict(pos, vel, u_hist, weights)
        return {n: Kinematics(p_hat[i], v_hat[i]) for i, n in enumerate(names)}

    def record(self, sent_s: float, u_m_s2: dict[str, F64]) -> None:
        """This tick's commands, about to be sent."""
        self._history.record(sent_s, u_m_s2)
