"""The one place that converts between the paper frame and NED.

The paper's frame has z up. We read it as ENU (x east, y north, z up), the usual z-up
companion of NED, so the conversion is a proper rotation (det = +1) and its own inverse:
NED = (y, x, -z).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def paper_to_ned(vec_paper: ArrayLike) -> NDArray[np.float64]:
    """Paper frame (ENU, z up) vectors shaped (..., 3) to NED."""
    return np.asarray(vec_paper, dtype=np.float64) @ _ENU_TO_NED.T


def ned_to_paper(vec_ned: ArrayLike) -> NDArray[np.float64]:
    """NED vectors shaped (..., 3) to the paper frame (ENU, z up)."""
    return np.asarray(vec_ned, dtype=np.float64) @ _ENU_TO_NED.T


def yaw_ned_from_paper(yaw_paper_rad: float) -> float:
    """Heading in the paper frame (from +x east, counter-clockwise) to NED yaw (from north, cw)."""
    return float(np.pi / 2 - yaw_paper_rad)
