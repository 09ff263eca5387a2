"""The disturbance-compensation stage of the formation tick (gcs.control.disturbance).

Per agent it keeps the last measured velocity and the commands it sent; each tick it updates d̂
from the interval since the last one, with the command the vehicle was flying then (sent D
earlier: the prediction's horizon), and the tick sends u − d̂. Off (`[disturbance_observer]
enabled = false`, or `gcs fly --no-disturbance-observer`), the stage is absent.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics
from gcs.control.disturbance import observe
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
        self._sent: deque[float] = deque()
        self._u: deque[F64] = deque()

    def update(self, measured: dict[str, Kinematics], now_s: float) -> dict[str, F64]:
        """d̂ of every measured agent, after this tick's measurement."""
        names = list(measured)
        rows = np.array([self._index[n] for n in names], dtype=int)
        vel = np.stack([measured[n].vel_m_s for n in names]) if names else np.zeros((0, 3))
        if self._last_t is not None and names and now_s > self._last_t:
            dt = now_s - self._last_t
            before = self._last_vel[rows]
            known = ~np.isnan(before).any(axis=1)
            applied = self._applied(now_s - dt / 2)[rows]  # in force over the interval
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
        row = np.zeros((len(self._index), 3))
        for name, u in u_sent_m_s2.items():
            row[self._index[name]] = u
        self._sent.append(sent_s)
        self._u.append(row)
        keep = float(self._delay.max()) + 1.0
        while len(self._sent) > 1 and self._sent[1] <= sent_s - keep:
            self._sent.popleft()
            self._u.popleft()

    def _applied(self, plant_t_s: float) -> F64:
        """Per axis, the command in force at plant time t: the last one sent by t − D."""
        out = np.zeros((len(self._index), 3))
        if not self._sent:
            return out
        sent = np.array(self._sent)
        for axis, delay in enumerate(self._delay):
            k = int(np.searchsorted(sent, plant_t_s - delay, side="right")) - 1
            if k >= 0:
                out[:, axis] = self._u[k][:, axis]
        return out
