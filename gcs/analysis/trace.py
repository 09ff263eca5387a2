"""A flight as sampled arrays, paper frame: what the metrics, reports and plots read."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Trace:
    t_s: F64  # (T,)
    l0_pos_m: F64  # (T, 3)
    l0_vel_m_s: F64
    l0_u_m_s2: F64  # l0's commanded (3.1) input
    leader_pos_m: F64  # (T, M, 3)
    leader_vel_m_s: F64
    leader_u_m_s2: F64
    follower_pos_m: F64  # (T, N, 3)
    follower_vel_m_s: F64
    follower_u_sat_m_s2: F64
    follower_beta: F64  # (T, N)

    def since(self, t0_s: float) -> Trace:
        """The samples from t0 on, with time restarted at 0."""
        keep = self.t_s >= t0_s - 1e-12
        fields = {k: v[keep] for k, v in self.__dict__.items()}
        fields["t_s"] = fields["t_s"] - t0_s
        return Trace(**fields)
