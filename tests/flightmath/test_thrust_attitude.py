import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flightmath import quaternion
from flightmath.frames import ned_to_paper, paper_to_ned
from flightmath.thrust_attitude import ThrustLimits, accel_from_attitude_thrust, attitude_thrust_from_accel

vec3 = arrays(np.float64, 3, elements=st.floats(-1e3, 1e3))
wide = ThrustLimits(hover_thrust=0.5, max_tilt_rad=np.deg2rad(89.0), thrust_min=0.0, thrust_max=1e9)


@given(vec3)
def test_frame_conversion_round_trips_and_is_a_rotation(v):
    assert np.allclose(ned_to_paper(paper_to_ned(v)), v)
    assert np.isclose(np.linalg.norm(paper_to_ned(v)), np.linalg.norm(v))


def test_paper_up_is_ned_down():
    assert np.allclose(paper_to_ned([0, 0, 1]), [0, 0, -1])
    assert np.allclose(paper_to_ned([1, 0, 0]), [0, 1, 0])  # paper x is east


@given(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(-6, 6),  # horizontal and vertical u, m/s²
    st.floats(-np.pi, np.pi),
)
def test_accel_to_setpoint_round_trip(ux, uy, uz, yaw):
    u = np.array([ux, uy, uz])
    q, thrust, limited = attitude_thrust_from_accel(u, yaw, wide)
    assert not limited
    assert np.isclose(np.linalg.norm(q), 1.0)
    back = accel_from_attitude_thrust(q, thrust, 0.5) + [0, 0, 9.81]
    assert np.allclose(back, u, atol=1e-9)
    assert np.isclose(quaternion.to_euler(q)[2], yaw, atol=1e-9) or abs(abs(yaw) - np.pi) < 1e-6


def test_hover_is_level_at_hover_thrust():
    q, thrust, limited = attitude_thrust_from_accel(np.zeros(3), 0.0, ThrustLimits(hover_thrust=0.4))
    assert np.allclose(q, [1, 0, 0, 0]) and np.isclose(thrust, 0.4) and not limited


def test_tilt_and_thrust_limits_apply_and_flag():
    lim = ThrustLimits(hover_thrust=0.5, max_tilt_rad=np.deg2rad(30), thrust_min=0.1, thrust_max=0.9)
    q, thrust, limited = attitude_thrust_from_accel(np.array([50.0, 0, 0]), 0.0, lim)
    roll, pitch, _ = quaternion.to_euler(q)
    assert limited and np.isclose(np.hypot(roll, pitch), np.deg2rad(30), atol=1e-6)
    _, thrust, limited = attitude_thrust_from_accel(np.array([0, 0, -100.0]), 0.0, lim)  # NED: up
    assert limited and thrust == 0.9
    _, thrust, limited = attitude_thrust_from_accel(np.array([0, 0, 9.81]), 0.0, lim)  # free fall
    assert limited and thrust == 0.1


@given(arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_quaternion_matrix_round_trip(q):
    q = quaternion.normalize(q)
    back = quaternion.from_rotation_matrix(quaternion.to_rotation_matrix(q))
    assert np.allclose(back, q, atol=1e-9) or np.allclose(back, -q, atol=1e-9)  # q ≡ −q


@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_euler_round_trip(roll, pitch, yaw):
    r, p, y = quaternion.to_euler(quaternion.from_euler(roll, pitch, yaw))
    assert np.allclose([r, p, y], [roll, pitch, yaw], atol=1e-9)


def _textbook_attitude_thrust(u, yaw_rad, limits):
    """The mapping in vector form, as first written: the reference for the component form."""
    g = limits.gravity_m_s2
    thrust_vec = np.asarray(u, np.float64) - np.array([0.0, 0.0, g])
    no_lift = -thrust_vec[..., 2] < 1e-6 * g
    up = np.where(no_lift, 1e-6 * g, -thrust_vec[..., 2])
    horiz = thrust_vec[..., :2]
    horiz_norm = np.linalg.norm(horiz, axis=-1)
    max_horiz = up * np.tan(limits.max_tilt_rad)
    tilted = horiz_norm > max_horiz
    scale = np.where(tilted, max_horiz / np.maximum(horiz_norm, 1e-12), 1.0)
    thrust_vec = np.concatenate([horiz * scale[..., None], -up[..., None]], axis=-1)
    body_z = -thrust_vec / np.linalg.norm(thrust_vec, axis=-1, keepdims=True)
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), body_z.shape[:-1])
    lateral = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=-1)
    body_x = np.cross(lateral, body_z)
    body_x /= np.linalg.norm(body_x, axis=-1, keepdims=True)
    body_y = np.cross(body_z, body_x)
    q = quaternion.from_rotation_matrix(np.stack([body_x, body_y, body_z], axis=-1))
    raw = np.linalg.norm(thrust_vec, axis=-1) * limits.hover_thrust / g
    thrust = np.clip(raw, limits.thrust_min, limits.thrust_max)
    return q, thrust, tilted | no_lift | (thrust != raw)


@given(
    arrays(np.float64, (5, 3), elements=st.floats(-40, 40)),
    st.floats(-np.pi, np.pi),
    st.floats(np.deg2rad(5), np.deg2rad(80)),
)
def test_the_component_form_is_the_vector_form_bit_for_bit(u, yaw, tilt):
    limits = ThrustLimits(hover_thrust=0.45, max_tilt_rad=tilt, thrust_min=0.05, thrust_max=0.95)
    for rows in (u, u[0]):  # rows, and a single vector
        got = attitude_thrust_from_accel(rows, yaw, limits)
        want = _textbook_attitude_thrust(rows, yaw, limits)
        assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
