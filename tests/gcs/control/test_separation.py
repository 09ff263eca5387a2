"""The separation guard (safety barrier certificates) on its own: identity when nothing is near,
every half-space kept, the nearest safe command, and a closed loop that never crosses D_s."""

import numpy as np
import scipy.sparse as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gcs.control.separation import GuardParams, guard_commands, pair_rows

P = GuardParams(barrier_m=0.55, brake_m_s2=2.0, gamma_1_s=2.0, range_m=5.0, drag_1_s=0.2137, u_max_m_s2=2.0)

coords = st.floats(-3.0, 3.0, allow_nan=False)
speeds = st.floats(-1.5, 1.5, allow_nan=False)


def _fleet(draw, n):
    pos = np.array([[draw(coords) for _ in range(3)] for _ in range(n)])
    vel = np.array([[draw(speeds) for _ in range(3)] for _ in range(n)])
    u = np.array([[draw(st.floats(-2.0, 2.0)) for _ in range(3)] for _ in range(n)])
    return pos, vel, u


@st.composite
def fleets(draw):
    return _fleet(draw, draw(st.integers(2, 6)))


def test_far_apart_the_guard_is_the_identity_bit_for_bit():
    pos = np.array([[0.0, 0, 0], [3.0, 0, 0], [0, 3.0, 0]])
    vel = np.zeros((3, 3))
    u = np.array([[0.3, -0.2, 0.1], [1.9, 0.0, -1.0], [0.0, 0.5, 0.0]])
    result = guard_commands(pos, vel, u, P)
    assert not result.guarded.any()
    assert np.array_equal(result.u_m_s2, u) and not result.delta_m_s2.any()


def test_out_of_range_pairs_are_not_considered():
    pos = np.array([[0.0, 0, 0], [6.0, 0, 0]])
    assert len(pair_rows(pos, np.zeros((2, 3)), P).b) == 0


@settings(max_examples=150, deadline=None)
@given(fleets())
def test_guarded_commands_keep_every_half_space(fleet):
    pos, vel, u = fleet
    result = guard_commands(pos, vel, u, P)
    rows = pair_rows(pos, vel, P)
    slack = np.einsum("ij,ij->i", rows.a, result.u_m_s2[rows.agent]) - rows.b
    kept = ~result.infeasible[rows.agent]  # e.g. two aircraft in one place: no safe command exists
    assert (slack[kept] <= 1e-5).all(), slack[kept].max()
    assert np.isfinite(result.u_m_s2).all()
    untouched = ~result.guarded
    assert np.array_equal(result.u_m_s2[untouched], u[untouched])
    feasible = result.guarded & ~result.infeasible
    assert (np.abs(result.u_m_s2[feasible]) <= np.maximum(P.u_max_m_s2, np.abs(u[feasible])) + 1e-6).all()


def test_one_constraint_gives_the_projection_onto_its_half_space():
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    vel = np.array([[0.8, 0, 0], [-0.8, 0, 0]])  # closing at 1.6 m/s, 1 m apart
    u = np.array([[0.5, 0.3, 0.0], [-0.5, -0.3, 0.0]])
    result = guard_commands(pos, vel, u, P)
    rows = pair_rows(pos, vel, P)
    for k in range(2):
        a, b, i = rows.a[k], rows.b[k], rows.agent[k]
        expected = u[i] - max(0.0, a @ u[i] - b) / (a @ a) * a
        assert np.allclose(result.u_m_s2[i], expected, atol=1e-6)
    assert result.guarded.all() and not result.infeasible.any()


def _closed_loop(guarded: bool) -> float:
    """Four aircraft swap corners through the middle at 50 Hz commands, 1 ms steps, with the
    guard's delay-free barrier: the closest any pair comes."""
    corners = np.array([[1.5, 0, 0], [-1.5, 0, 0], [0, 1.5, 0.05], [0, -1.5, -0.05]])
    pos, vel, goal = corners.copy(), np.zeros((4, 3)), -corners
    closest = np.inf
    for step in range(6000):
        if step % 20 == 0:
            u = np.clip(1.5 * (goal - pos) - 2.0 * vel, -2.0, 2.0)
            if guarded:
                u = guard_commands(pos, vel, u, P).u_m_s2
        vel += 0.001 * (u - P.drag_1_s * vel)
        pos += 0.001 * vel
        i, j = np.triu_indices(4, k=1)
        closest = min(closest, float(np.linalg.norm(pos[i] - pos[j], axis=1).min()))
    return closest


def test_in_closed_loop_no_pair_crosses_the_barrier_and_without_it_they_would():
    assert _closed_loop(guarded=False) < 0.2  # the test can fail: unguarded, they meet
    assert _closed_loop(guarded=True) >= P.barrier_m - 0.02


def test_pinned_between_the_ceiling_and_a_climbing_neighbour_the_fence_wins():
    from gcs.control.geofence import Fence, fence_rows

    fence = Fence(floor_m=-8.0, ceiling_m=4.0, radius_m=20.0, margin_m=1.0, gamma_1_s=2.0, drag_1_s=0.2137)
    pos = np.array([[0.0, 0.0, 3.1], [0.0, 0.0, 2.45]])  # above the barrier, a climbing one below
    vel = np.array([[0.0, 0.0, 0.2], [0.0, 0.0, 0.3]])
    params = GuardParams(**{**P.__dict__, "fence": fence})
    result = guard_commands(pos, vel, np.array([[0.0, 0.0, 0.8], [0.0, 0.0, 0.8]]), params)
    rows = fence_rows(pos, vel, fence)
    slack = np.einsum("ij,ij->i", rows.a, result.u_m_s2[rows.agent]) - rows.b
    assert (slack <= 1e-5).all()  # every fence row kept, the pair's given up where it must be
    assert result.u_m_s2[0, 2] < 0 and result.infeasible[0]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=4),
    st.lists(st.floats(-3, 3), min_size=4, max_size=4),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5)),
)
def test_the_closed_form_step_is_the_qps_solution_where_it_answers(rows, rhs, nominal):
    from gcs.control import separation

    a = np.array(rows)
    assume((np.linalg.norm(a, axis=1) > 0.1).all())
    b, u_nom = np.array(rhs[: len(a)]), np.array(nominal)
    box = np.full(3, 4.0)
    closed = separation._one_row_projection(a, b, u_nom, np.maximum(box, np.abs(u_nom)))
    if closed is None:
        return
    in_box = sp.vstack([sp.csc_matrix(a), sp.eye(3)], format="csc")
    full = np.maximum(box, np.abs(u_nom))
    qp, ok = separation._osqp(u_nom, in_box, np.r_[np.full(len(b), -np.inf), -full], np.r_[b, full])
    assert ok
    assert np.allclose(closed, qp, atol=1e-5)


@settings(max_examples=150, deadline=None)
@given(fleets(), st.data())
def test_an_aircraft_guarded_alone_against_the_others_gets_its_joint_command(fleet, data):
    """`gcs agent` guards its own aircraft with the others as obstacles (`solved=1`, itself first):
    each aircraft's QP holds only its own rows, so its command is the one the joint guard gives
    it (exactly where one row binds, to the solver's tolerance where several do)."""
    pos, vel, u = fleet
    joint = guard_commands(pos, vel, u, P)
    i = data.draw(st.integers(0, len(u) - 1))
    order = [i, *(k for k in range(len(u)) if k != i)]
    others_u = np.zeros_like(u[order])
    others_u[0] = u[i]  # the others' commands are not known to this agent: zeros
    alone = guard_commands(pos[order], vel[order], others_u, P, solved=1)
    assert alone.guarded[0] == joint.guarded[i] and not alone.guarded[1:].any()
    assert alone.infeasible[0] == joint.infeasible[i]
    assert np.allclose(alone.u_m_s2[0], joint.u_m_s2[i], atol=1e-6), (alone.u_m_s2[0], joint.u_m_s2[i])
    assert np.array_equal(alone.u_m_s2[1:], others_u[1:])


def _inside(closing_m_s: float) -> np.ndarray:
    """The guarded command of a pair 0.5 m apart (inside D_s = 0.55 m) closing at this rate."""
    pos = np.array([[0.0, 0, 0], [0.5, 0, 0]])
    vel = np.array([[closing_m_s / 2, 0, 0], [-closing_m_s / 2, 0, 0]])
    return guard_commands(pos, vel, np.zeros((2, 3)), P).u_m_s2


def test_inside_the_barrier_the_pair_is_sent_back_out_gently_whatever_the_noise_on_its_rate():
    """Noise of ±0.05 m/s on the closing rate (an estimate's) must not swing the command: the
    paper's barrier taken with a tiny room there asked for ±7 m/s² by the rate's sign."""
    closing, opening = _inside(0.05), _inside(-0.05)
    assert closing[0, 0] < 0 < closing[1, 0]  # pushed apart, each its way
    assert np.abs(closing - opening).max() < 0.5, (closing, opening)
    assert np.abs(_inside(0.3)).max() < 2.0  # closing fast inside: firmly, within the box


def test_inside_the_barrier_the_condition_meets_the_papers_at_the_barrier():
    pos_out = np.array([[0.0, 0, 0], [0.55 + 1e-9, 0, 0]])
    pos_in = np.array([[0.0, 0, 0], [0.55 - 1e-9, 0, 0]])
    vel = np.array([[0.1, 0, 0], [-0.1, 0, 0]])
    h_out, h_in = pair_rows(pos_out, vel, P).h, pair_rows(pos_in, vel, P).h
    assert np.allclose(h_out, h_in, atol=1e-3)  # h = s on both sides of d = D_s
