"""The disturbance-compensation stage of the formation tick (gcs.control.disturbance).

Per agent it keeps the last measured velocity and the commands it sent; each tick it updates d̂
from the interval since the last one, with the command the vehicle was flying then (sent D
earlier: the prediction's horizon), and the tick sends u − d̂. Off (`[disturbance_observer]
enabled = false`, or `gcs fly --no-disturbance-observer`), the stage is absent.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics
from gcs.control.disturbance import observe
from gcs.flight.command_history import CommandHistory
from gcs.mission.model import DisturbanceObserverConfig, Prediction

F64 = NDArray[np.float64]


class DisturbanceCompensator:
    def __init__(
        self, names: tuple[str, ...], config: DisturbanceObserverConfig, prediction: Prediction,
        drag_1_s: float,
    ) -> None:  # fmt: skip
        self._config, self._drag = config, drag_1_s
        self._delay = np.asarray(prediction.horizon_paper_s if prediction.enabled else (0.0,) * 3)
        self._index = {n: i for i, n in enumerate(names)}
        self.d_hat = np.zeros((len(names), 3))
        self._last_vel = np.full((len(names), 3), np.nan)
        self._last_t: float | None = None
        self._history = CommandHistory(names, float(self._delay.max()) + 1.0)

    def update(self, measured: dict[str, Kinematics], now_s: float) -> dict[str, F64]:
        """d̂ of every measured agent, after this tick's measurement."""
        names = list(measured)
        rows = np.array([self._index[n] for n in names], dtype=int)
        vel = np.stack([measured[n].vel_m_s for n in names]) if names else np.zeros((0, 3))
        if self._last_t is not None and names and now_s > self._last_t:
            dt = now_s - self._last_t
            before = self._last_vel[rows]
            known = ~np.isnan(before).any(axis=1)
            applied = self._history.in_force(now_s - dt / 2, self._delay)[rows]  # over the interval
            mid_vel = 0.5 * (vel + np.where(np.isnan(before), vel, before))
            c = self._config
            updated = observe(self.d_hat[rows], vel - np.nan_to_num(before), dt, applied, mid_vel, self._drag,
                              c.tau_s, c.limit_m_s2)  # fmt: skip
            self.d_hat[rows] = np.where(known[:, None], updated, self.d_hat[rows])
        self._last_vel[:] = np.nan
        self._last_vel[rows] = vel
        self._last_t = now_s
        return {n: self.d_hat[self._index[n]].copy() for n in names}

    def record(self, sent_s: float, u_sent_m_s2: dict[str, F64]) -> None:
        """This tick's commands as sent (u − d̂)."""
        self._history.record(sent_s, u_sent_m_s2)
