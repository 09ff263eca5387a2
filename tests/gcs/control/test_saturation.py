import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gcs.control.saturation import sat_alpha, saturate_input

reals = st.floats(-1e6, 1e6, allow_nan=False)
alphas = st.floats(0.05, 1.0)


@given(reals, alphas)
def test_sat_alpha_is_bounded_odd_and_matches_definition(x, alpha):
    y = float(sat_alpha(x, alpha))
    assert abs(y) <= 1.0
    assert float(sat_alpha(-x, alpha)) == -y
    if abs(x) > 1:
        assert y == np.sign(x)
    else:
        assert np.isclose(y, np.sign(x) * abs(x) ** alpha)


@given(reals, reals, alphas)
def test_sat_alpha_is_monotone(a, b, alpha):
    lo, hi = min(a, b), max(a, b)
    assert sat_alpha(lo, alpha) <= sat_alpha(hi, alpha)


def test_sat_alpha_one_is_clip():
    x = np.linspace(-3, 3, 61)
    assert np.allclose(sat_alpha(x, 1.0), np.clip(x, -1, 1))


@given(st.lists(reals, min_size=1, max_size=9), st.floats(0.01, 100))
def test_input_saturation_bounds_each_axis(values, upsilon):
    u = np.array(values)
    s = saturate_input(u, upsilon)
    assert np.all(np.abs(s) <= upsilon)
    inside = np.abs(u) <= upsilon
    assert np.array_equal(s[inside], u[inside])
    assert np.all(np.sign(s[~inside]) == np.sign(u[~inside]))
