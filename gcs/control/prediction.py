"""Predictor feedback for the actuation delay: the state when a command sent now takes effect.

A real multicopter does not realise the commanded acceleration at once: the attitude loop, the
mavlink-to-mixer pipeline and the motors put ~0.25 s between a SET_ATTITUDE_TARGET and the
horizontal acceleration it asks for on PX4 SIH (vertical: ~0.07 s, thrust only). Modelled as an
input delay D per axis on the vehicle model (3.2), ẍ(t) = −c ẋ(t) + u(t − D), c = K/m, the
state D ahead follows exactly from the state now and the commands of the last D seconds, which
are already on their way (the classic predictor of Artstein, IEEE TAC 1982; Smith's for
stable plants). The law then acts on the predicted state, so on the model it sees no delay.

With commands held piecewise constant, the prediction is linear in them:
    v̂ = e^{−cD} v + Σ_j g_j u_j,    p̂ = p + (1 − e^{−cD})/c v + Σ_j f_j u_j,
where g_j, f_j integrate the drag's decay over the part of the window [now, now + D) during
which command j acts (`window_weights`). Pure and vectorised over agents and axes.

Over a link the measurement is itself late: a sample taken `a` seconds before now (its age, from
the vehicle's stamp through the link's clock sync) is carried over [now − a, now + D) instead,
with the commands that acted on the plant since it was taken (`sample_age_s`, per agent).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def _decay_integrals(alpha: F64, beta: F64, c: float) -> tuple[F64, F64]:
    """∫ e^{−c r} dr and ∫ (1 − e^{−c r})/c dr over r in [alpha, beta] (time to the window's end)."""
    if c * float(np.max(beta, initial=0.0)) < 1e-2:
        # For a small c both closed forms fail: ((β − α) − g) / c cancels catastrophically, and
        # c (β − α) can underflow to 0 in g's (a subnormal c), giving g = 0: their series instead
        span, p2, p3, p4 = (beta**k - alpha**k for k in (1, 2, 3, 4))
        g = span - c * p2 / 2.0 + c * c * p3 / 6.0 - c**3 * p4 / 24.0
        return g, p2 / 2.0 - c * p3 / 6.0 + c * c * p4 / 24.0
    g = np.exp(-c * alpha) * -np.expm1(-c * (beta - alpha)) / c
    return g, ((beta - alpha) - g) / c


def window_weights(
    sent_s: F64, now_s: float, horizon_s: F64, drag_1_s: float, sample_age_s: F64 | None = None
) -> tuple[F64, F64, F64, F64]:
    """Weights of the prediction over [now − a, now + D) for commands sent at `sent_s` (oldest
    first, all before now; command j is held until command j + 1, the last until now).

    Returns (g, f, e, phi): g and f shaped (K, 3) as above, e = e^{−c(a + D)} and
    phi = (1 − e)/c shaped (3,), per axis (D may differ per axis). With `sample_age_s` (N,), the
    age a of each agent's sample, g and f are (N, K, 3) and e and phi (N, 3); D may then be
    given per agent too, (N, 3) (a command's own trip over the link adds to its delay).
    """
    sent = np.asarray(sent_s, dtype=np.float64)
    ends = np.append(sent[1:], now_s)
    age = np.zeros(1) if sample_age_s is None else np.asarray(sample_age_s, dtype=np.float64)
    horizon = np.broadcast_to(np.asarray(horizon_s, dtype=np.float64), (len(age), 3))[:, None, :]
    window_start = (now_s - age)[:, None, None]  # (N, 1, 1)
    window_end = now_s + horizon  # (N, 1, 3)
    # plant time during which command j acts: [sent_j + D, ends_j + D), clipped to the window
    start = np.maximum(sent[None, :, None] + horizon, window_start)  # (N, K, 3)
    stop = np.broadcast_to(ends[None, :, None] + horizon, start.shape)
    active = stop > start
    alpha = np.where(active, window_end - stop, 0.0)  # time from the piece's end to the window's
    beta = np.where(active, window_end - start, 0.0)
    g, f = _decay_integrals(alpha, beta, drag_1_s)
    length = age[:, None] + horizon[:, 0, :]  # (N, 3)
    phi, _ = _decay_integrals(np.zeros_like(length), length, drag_1_s)
    decay = np.exp(-drag_1_s * length)
    if sample_age_s is None:
        return g[0], f[0], decay[0], phi[0]
    return g, f, decay, phi


def predict(
    pos_m: F64, vel_m_s: F64, u_hist_m_s2: F64, weights: tuple[F64, F64, F64, F64]
) -> tuple[F64, F64]:
    """(p̂, v̂) of every agent: pos and vel (N, 3), its commands `u_hist` (K, N, 3) oldest first;
    `weights` from `window_weights`, shared by all agents or per agent (with sample ages)."""
    g, f, decay, phi = weights
    spec = "kna,ka->na" if g.ndim == 2 else "kna,nka->na"
    v_hat = decay * vel_m_s + np.einsum(spec, u_hist_m_s2, g)
    p_hat = pos_m + phi * vel_m_s + np.einsum(spec, u_hist_m_s2, f)
    return p_hat, v_hat
