"""External accelerations: the paper's disturbance d(t) and nothing else (wind acts via drag)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import paper_to_ned

F64 = NDArray[np.float64]


def paper_disturbance_ned_m_s2(t_s: float) -> F64:
    """d(t) = [0.001 sin 2t, 0.003 sin 3t, 0.004 cos 5t] m/s^2 in the paper frame, as NED."""
    d_paper = np.array([0.001 * np.sin(2 * t_s), 0.003 * np.sin(3 * t_s), 0.004 * np.cos(5 * t_s)])
    return paper_to_ned(d_paper)
