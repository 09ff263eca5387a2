"""The separation guard's QP in closed form (gcs.control.nearest_point), against OSQP."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gcs.control.nearest_point import nearest_point
from gcs.control.separation import _osqp

vec = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))


def _osqp_nearest(g, h, u0):
    x, ok = _osqp(u0, sp.csc_matrix(g), np.full(len(h), -np.inf), h)
    return x, ok and bool(((g @ x - h) <= 1e-6).all())


@settings(max_examples=300, deadline=None)
@given(
    st.lists(vec, min_size=1, max_size=10),
    st.lists(st.floats(-3, 3), min_size=10, max_size=10),
    st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(-8, 8)),
    st.floats(0.5, 6.0),
)
def test_it_is_osqps_solution_and_empty_exactly_where_osqp_finds_none(rows, rhs, nominal, box):
    a = np.array(rows)
    assume((np.linalg.norm(a, axis=1) > 0.1).all())
    g = np.vstack([a, np.eye(3), -np.eye(3)])
    h = np.r_[np.array(rhs[: len(a)]), np.full(6, box)]
    u0 = np.array(nominal)
    ours = nearest_point(g, h, u0)
    theirs, solved = _osqp_nearest(g, h, u0)
    if ours is None:
        assert not solved, (theirs, g @ theirs - h)
        return
    assert ((g @ ours - h) <= 1e-9).all()  # every row kept, exactly
    if solved:
        # As near as OSQP's point, to OSQP's tolerance (its point may break a row by ~1e-9 and so
        # be nearer; on nearly parallel rows it moved 3e-5 along them for it): with both feasible
        # and the objective strictly convex, equal distances are one point.
        assert np.sum((ours - u0) ** 2) == pytest.approx(np.sum((theirs - u0) ** 2), abs=1e-6)


def test_a_point_inside_is_its_own_nearest_and_a_corner_is_found():
    g = np.vstack([np.eye(3), -np.eye(3)])
    h = np.ones(6)
    assert np.array_equal(nearest_point(g, h, np.array([0.2, -0.3, 0.5])), [0.2, -0.3, 0.5])
    assert np.allclose(nearest_point(g, h, np.array([3.0, -4.0, 9.0])), [1.0, -1.0, 1.0])


def test_repeated_parallel_and_empty_rows_neither_fail_nor_fool_it():
    g = np.array([[1.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [0, 1.0, 0], [0, 0, 0]])
    h = np.array([1.0, 1.0, 2.0, 0.5, 0.0])  # x ≤ 1 three times over, y ≤ 0.5, 0 ≤ 0
    assert np.allclose(nearest_point(g, h, np.array([2.0, 2.0, 7.0])), [1.0, 0.5, 7.0])
    both = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    assert nearest_point(both, np.array([-1.0, -1.0]), np.zeros(3)) is None  # x ≤ −1 and x ≥ 1
    assert nearest_point(np.zeros((1, 3)), np.array([-1.0]), np.zeros(3)) is None  # 0 ≤ −1
