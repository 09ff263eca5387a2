"""Hamilton product: the batched form equals the textbook components and keeps unit norm."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flightmath import quaternion

quats = arrays(np.float64, st.tuples(st.integers(1, 5), st.just(4)), elements=st.floats(-2, 2))


def _textbook(p, q):  # type: ignore[no-untyped-def]
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ])  # fmt: skip


@given(quats, quats)
def test_multiply_is_the_hamilton_product_row_by_row(p, q):
    n = min(len(p), len(q))
    got = quaternion.multiply(p[:n], q[:n])
    assert got.shape == (n, 4)
    for i in range(n):
        np.testing.assert_allclose(got[i], _textbook(p[i], q[i]), atol=1e-12)


def test_multiply_broadcasts_and_keeps_unit_norm():
    rng = np.random.default_rng(0)
    p = quaternion.normalize(rng.normal(size=(3, 2, 4)))
    q = quaternion.normalize(rng.normal(size=(2, 4)))
    got = quaternion.multiply(p, q)
    assert got.shape == (3, 2, 4)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0)
    np.testing.assert_allclose(quaternion.multiply(p[1, 0], q[0]), got[1, 0])
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(quaternion.multiply(p, quaternion.conjugate(p))[..., 0], 1.0)
    np.testing.assert_allclose(quaternion.multiply(identity, q), q)


@given(arrays(np.float64, (6, 3), elements=st.floats(-0.8, 0.8)))
def test_near_level_rows_take_the_short_path_to_the_same_bits(euler):
    rot = quaternion.to_rotation_matrix(quaternion.from_euler(euler[:, 0], euler[:, 1], euler[:, 2]))
    upside_down = quaternion.to_rotation_matrix(quaternion.from_euler(np.pi, 0.1, 0.2))
    short = quaternion.from_rotation_matrix(rot)  # every row picks w
    general = quaternion.from_rotation_matrix(np.concatenate([rot, upside_down[None]]))
    assert np.array_equal(short, general[:-1])


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_the_scalar_euler_angles_are_the_vectorised_ones(roll: float, pitch: float, yaw: float) -> None:
    q = tuple(quaternion.from_euler(roll, pitch, yaw).tolist())
    assert np.allclose(quaternion.euler_of(q), [float(a) for a in quaternion.to_euler(q)], atol=1e-9)
