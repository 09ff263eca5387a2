import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.control.follower_law import follower_adaptive_law, initial_alpha, riccati_gain
from gcs.control.graph import EdgeList
from gcs.mission import load_mission

KMV = 0.1 / 0.468


def test_riccati_solution_satisfies_its_equation_and_the_paper_preset():
    g = riccati_gain(KMV, zeta=2.0, iota=0.1)
    assert np.allclose(g.residual(2.0, 0.1), 0, atol=1e-12)
    assert np.allclose(g.q, 0.1409 * np.eye(3), atol=1e-4)
    assert np.allclose(g.k, -g.q)
    assert np.min(np.linalg.eigvalsh(g.q)) > 0


def test_paper_iota_gives_a_different_q():
    assert np.allclose(riccati_gain(KMV, 2.0, 0.2).q, 0.2270 * np.eye(3), atol=1e-4)


@given(st.floats(0.01, 5), st.floats(0.01, 1.0))
def test_riccati_residual_vanishes_for_any_parameters(zeta, iota):
    g = riccati_gain(KMV, zeta, iota)
    assert np.abs(g.residual(zeta, iota)).max() < 1e-9


@settings(max_examples=200)
@given(arrays(np.float64, (3, 3), elements=st.floats(-50, 50)))
def test_beta_cannot_fall_below_one(vel):
    """At β_f = 1, β̇_f = ϱ‖K e_fl‖ ≥ 0, so β_f(t) ≥ 1 for all time (Section 4)."""
    mission = load_mission("triangle")
    fg = mission.follower_gains
    edges = EdgeList.undirected(3, [(0, 1, 1.0), (1, 2, 1.0)])
    cmd = follower_adaptive_law(
        vel,
        np.zeros((3, 3)),
        edges,
        np.array([1.0, 0, 0]),
        initial_alpha(fg, 3),
        np.ones(3),
        riccati_gain(KMV, fg.zeta, fg.iota),
        fg,
    )
    assert np.all(cmd.beta_dot >= 0)
    assert np.all(np.abs(cmd.u_sat_m_s2) <= fg.upsilon)


def test_follower_command_opposes_its_velocity_error():
    mission = load_mission("triangle")
    fg = mission.follower_gains
    edges = EdgeList.undirected(1, [])
    cmd = follower_adaptive_law(
        np.array([[1.0, 0, 0]]),
        np.zeros((1, 3)),
        edges,
        np.array([1.0]),
        initial_alpha(fg, 1),
        np.array([1.1]),
        riccati_gain(KMV, fg.zeta, fg.iota),
        fg,
    )
    assert cmd.u_m_s2[0, 0] < 0
