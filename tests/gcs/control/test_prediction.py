"""The delay predictor against a brute-force simulation of ẍ = −c ẋ + u(t − D)."""

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.control.prediction import predict, window_weights


def simulate(p, v, sent, u, now, horizon, c, dt=1e-5):
    """Integrate each axis from `now` to now + D with the delayed, held commands."""
    p, v = np.array(p, float), np.array(v, float)
    out_p, out_v = p.copy(), v.copy()
    for a in range(3):
        pa, va, t = p[:, a].copy(), v[:, a].copy(), now
        while t < now + horizon[a] - dt / 2:
            k = np.searchsorted(sent, t - horizon[a], side="right") - 1  # command in force
            ua = u[k, :, a] if k >= 0 else 0.0
            va += (ua - c * va) * dt
            pa += va * dt
            t += dt
        out_p[:, a], out_v[:, a] = pa, va
    return out_p, out_v


@settings(max_examples=15, deadline=None)
@given(
    st.floats(0.0, 0.5),
    st.floats(0.02, 0.35),
    st.floats(0.02, 0.35),
    st.integers(0, 10_000),
)
def test_prediction_matches_the_delayed_double_integrator(c, d_h, d_v, seed):
    rng = np.random.default_rng(seed)
    n, k = 3, 25
    sent = np.cumsum(rng.uniform(0.015, 0.025, k))  # irregular real-time ticks
    now = sent[-1] + rng.uniform(0.015, 0.025)
    u = rng.normal(0, 2, (k, n, 3))
    p, v = rng.normal(0, 1, (n, 3)), rng.normal(0, 1, (n, 3))
    horizon = np.array([d_h, d_h, d_v])
    p_hat, v_hat = predict(p, v, u, window_weights(sent, now, horizon, c))
    p_ref, v_ref = simulate(p, v, sent, u, now, horizon, c)
    assert np.allclose(p_hat, p_ref, atol=2e-4) and np.allclose(v_hat, v_ref, atol=2e-4)


def test_no_horizon_is_no_prediction():
    sent, u = np.array([0.0, 0.02]), np.ones((2, 1, 3))
    p, v = np.array([[1.0, 2.0, 3.0]]), np.array([[0.5, 0.0, -0.5]])
    p_hat, v_hat = predict(p, v, u, window_weights(sent, 0.04, np.zeros(3), 0.2))
    assert np.allclose(p_hat, p) and np.allclose(v_hat, v)


def test_commands_older_than_the_window_are_already_in_the_state():
    sent = np.array([0.0, 0.02, 0.5])  # the first two ended long before now - D
    u = np.array([[[100.0, 0, 0]], [[100.0, 0, 0]], [[1.0, 0, 0]]])
    weights = window_weights(sent, 0.52, np.full(3, 0.1), 0.0)
    p_hat, v_hat = predict(np.zeros((1, 3)), np.zeros((1, 3)), u, weights)
    # in the window [0.52, 0.62): the command sent at 0.02 s (in force until 0.6 s), then the one
    # sent at 0.5 s; the first one's part is already in the state
    assert abs(v_hat[0, 0] - (100.0 * 0.08 + 1.0 * 0.02)) < 1e-9
    assert abs(p_hat[0, 0] - (100.0 * 0.08 * (0.08 / 2 + 0.02) + 1.0 * 0.02**2 / 2)) < 1e-9


def simulate_from(p, v, sent, u, t0, t1, horizon, c, dt=1e-5):
    """Integrate one agent (rows of p, v) from t0 to t1[a] per axis with the delayed commands."""
    p, v = np.array(p, float), np.array(v, float)
    for a in range(3):
        t = t0
        while t < t1[a] - dt / 2:
            k = np.searchsorted(sent, t - horizon[a], side="right") - 1
            ua = u[k, a] if k >= 0 else 0.0
            v[a] += (ua - c * v[a]) * dt
            p[a] += v[a] * dt
            t += dt
    return p, v


@settings(max_examples=10, deadline=None)
@given(st.floats(0.0, 0.5), st.floats(0.02, 0.2), st.integers(0, 10_000))
@example(c=5e-324, delay=0.1, seed=103)  # a subnormal drag: c * t underflowed to 0 (found by hypothesis)
def test_a_late_sample_is_carried_from_when_it_was_taken(c, delay, seed):
    rng = np.random.default_rng(seed)
    n, k = 3, 30
    sent = np.cumsum(rng.uniform(0.015, 0.025, k))
    now = sent[-1] + 0.02
    ages = rng.uniform(0.0, 0.15, n)  # each agent's sample, taken `age` before now
    u = rng.normal(0, 2, (k, n, 3))
    p, v = rng.normal(0, 1, (n, 3)), rng.normal(0, 1, (n, 3))
    horizon = np.array([delay, delay, delay / 2])
    p_hat, v_hat = predict(p, v, u, window_weights(sent, now, horizon, c, sample_age_s=ages))
    for i in range(n):
        p_ref, v_ref = simulate_from(p[i], v[i], sent, u[:, i], now - ages[i], now + horizon, horizon, c)
        assert np.allclose(p_hat[i], p_ref, atol=3e-4) and np.allclose(v_hat[i], v_ref, atol=3e-4)


def test_fresh_samples_predict_as_without_ages():
    rng = np.random.default_rng(1)
    sent, u = np.cumsum(np.full(10, 0.02)), rng.normal(0, 1, (10, 2, 3))
    p, v, horizon = rng.normal(0, 1, (2, 3)), rng.normal(0, 1, (2, 3)), np.array([0.1, 0.1, 0.05])
    shared = predict(p, v, u, window_weights(sent, 0.21, horizon, 0.2))
    per_agent = predict(p, v, u, window_weights(sent, 0.21, horizon, 0.2, sample_age_s=np.zeros(2)))
    assert np.allclose(shared[0], per_agent[0]) and np.allclose(shared[1], per_agent[1])


def test_per_agent_delays_predict_each_agent_as_alone():
    rng = np.random.default_rng(3)
    sent, u = np.cumsum(np.full(20, 0.02)), rng.normal(0, 1, (20, 3, 3))
    p, v = rng.normal(0, 1, (3, 3)), rng.normal(0, 1, (3, 3))
    ages, delays = (
        np.array([0.0, 0.03, 0.07]),
        np.array([[0.1, 0.1, 0.05], [0.12, 0.12, 0.07], [0.15, 0.15, 0.1]]),
    )
    together = predict(p, v, u, window_weights(sent, 0.41, delays, 0.2, sample_age_s=ages))
    for i in range(3):
        alone = predict(
            p[i : i + 1],
            v[i : i + 1],
            u[:, i : i + 1],
            window_weights(sent, 0.41, delays[i], 0.2, ages[i : i + 1]),
        )
        assert np.allclose(together[0][i], alone[0][0]) and np.allclose(together[1][i], alone[1][0])
