"""A disturbance observer for the vehicle model (3.2): the acceleration the model does not explain.

Model: ẍ = u(t − D) − c ẋ + d, c = K/m, with D the actuation delay of `prediction`. The paper's
laws have no integral action, so a constant d (a trim or tilt-estimate error of the autopilot, a
steady wind) leaves a standing formation error: on PX4 SIH, 0.2-0.5 m/s² per vehicle, slowly
varying, left decimetres (docs/results.md). The observer low-passes what the measured
acceleration leaves unexplained, d̂ ← d̂ + (Δv/Δt − (u − c v) − d̂) Δt/τ, and the commands are
sent as u − d̂, so the laws see the model they were proven on (disturbance-observer-based
control: Chen, Yang, Guo and Li, IEEE Trans. Ind. Electron. 63(2), 2016). Pure and vectorised.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def observe(
    d_hat: F64, dv_m_s: F64, dt_s: float, applied_u_m_s2: F64, vel_m_s: F64, drag_1_s: float, tau_s: float,
    limit_m_s2: float,
) -> F64:  # fmt: skip
    """d̂ after one interval dt: all (N, 3); `applied_u` is the command the vehicle flew over it."""
    unexplained = dv_m_s / dt_s - (applied_u_m_s2 - drag_1_s * vel_m_s)
    d_new = d_hat + (unexplained - d_hat) * min(1.0, dt_s / tau_s)
    return np.clip(d_new, -limit_m_s2, limit_m_s2)
