"""The velocity observer: a velocity that disagrees with the positions is pulled onto them."""

import math

from gcs.vehicle.velocity import VelocityBiasObserver


def test_a_biased_velocity_converges_to_the_positions_derivative():
    obs = VelocityBiasObserver(tau_s=0.2)
    true_v = (1.0, -0.5, 0.2)
    for k in range(200):  # 4 s at 50 Hz; the autopilot says 0.5 m/s too much east
        t = 0.02 * k
        pos = tuple(v * t for v in true_v)
        got = obs.correct(t, pos, (true_v[0], true_v[1] + 0.5, true_v[2]))
    assert all(math.isclose(a, b, abs_tol=1e-6) for a, b in zip(got, true_v, strict=True))


def test_a_consistent_vehicle_is_left_alone_and_a_position_jump_resets():
    obs = VelocityBiasObserver(tau_s=0.2)
    for k in range(50):
        t = 0.02 * k
        got = obs.correct(t, (0.3 * t, 0.0, 0.0), (0.3, 0.0, 0.0))
        assert all(abs(a - b) < 1e-12 for a, b in zip(got, (0.3, 0.0, 0.0), strict=True))
    # an EKF origin reset moves the local position by 10 m in one sample: not motion
    got = obs.correct(1.0, (0.3 + 10.0, 0.0, 0.0), (0.3, 0.0, 0.0))
    assert got == (0.3, 0.0, 0.0) and obs.bias == [0.0, 0.0, 0.0]


def test_off_means_the_autopilots_velocity():
    obs = VelocityBiasObserver(tau_s=0.0)
    obs.correct(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert obs.correct(0.02, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
