"""External accelerations: the paper's disturbance d(t) and nothing else (wind acts via drag)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import paper_to_ned

F64 = NDArray[np.float64]


def paper_disturbance_ned_m_s2(t_s: float) -> F64:
    """d(t) = [0.001 sin 2t, 0.003 sin 3t, 0.004 cos 5t] m/s^2 in the paper frame, as NED."""
    # math.sin/cos: numpy's own give the same bits but cost a ufunc call each on a scalar.
    d_paper = np.array([0.001 * math.sin(2 * t_s), 0.003 * math.sin(3 * t_s),
                        0.004 * math.cos(5 * t_s)])  # fmt: skip
    return paper_to_ned(d_paper)
