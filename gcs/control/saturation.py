"""The two saturations of Definition 2.1."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def sat_alpha(x: ArrayLike, alpha: float) -> NDArray[np.float64]:
    """(2.5): sign(x) for |x| > 1, sign(x)|x|^α otherwise, element-wise."""
    x = np.asarray(x, dtype=np.float64)
    return np.sign(x) * np.minimum(np.abs(x), 1.0) ** alpha


def saturate_input(u: ArrayLike, upsilon: float) -> NDArray[np.float64]:
    """Follower input saturation sat(u) = sign(u) min(|u|, Υ), per axis."""
    return np.clip(np.asarray(u, dtype=np.float64), -upsilon, upsilon)
