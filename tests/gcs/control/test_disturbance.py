"""The disturbance observer finds a constant unmodelled acceleration and leaves the model alone."""

import numpy as np

from gcs.control.disturbance import observe


def test_a_constant_disturbance_is_found_within_a_few_time_constants():
    c, dt, tau = 0.2, 0.02, 1.0
    d_true = np.array([[0.3, -0.4, 0.05]])
    v, d_hat = np.zeros((1, 3)), np.zeros((1, 3))
    rng = np.random.default_rng(0)
    for _ in range(int(5 * tau / dt)):
        u = rng.normal(0, 1, (1, 3))
        v_next = v + (u - c * v + d_true) * dt
        d_hat = observe(d_hat, v_next - v, dt, u, 0.5 * (v + v_next), c, tau, 1.5)
        v = v_next
    assert np.allclose(d_hat, d_true, atol=0.01)


def test_the_model_alone_gives_nothing_and_the_estimate_is_bounded():
    v = np.array([[1.0, 0.0, 0.0]])
    u = np.array([[0.5, 0.2, 0.0]])
    dv = (u - 0.2 * v) * 0.02
    assert np.allclose(observe(np.zeros((1, 3)), dv, 0.02, u, v, 0.2, 1.0, 1.5), 0.0)
    huge = observe(
        np.zeros((1, 3)), np.full((1, 3), 10.0), 0.02, np.zeros((1, 3)), np.zeros((1, 3)), 0.2, 0.01, 1.5
    )
    assert np.all(np.abs(huge) <= 1.5)
