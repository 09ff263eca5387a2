"""The tuned physics step gives the textbook step's numbers bit for bit (physics_reference.py), row by row,
over whole flights of mixed fleets: airborne and resting, both attitude models, rate-only and
motors-off rows, thrust outside 0..1, disturbance on and off, zero and tiny rotations."""

from __future__ import annotations

import copy

import numpy as np
import physics_reference as ref
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_sim.physics import ActuatorCommands, FleetState, PhysicalParams, RigidBodyPhysics, rotations
from flightmath import quaternion

DT = 0.0025


def _fleet(rng: np.random.Generator, n: int) -> tuple[FleetState, PhysicalParams, np.ndarray]:
    pos = np.c_[rng.normal(0, 5, (n, 2)), np.where(rng.random(n) < 0.4, 0.0, -rng.uniform(0, 3, n))]
    state = FleetState.at_rest(pos, rng.uniform(-3, 3, n))
    state.vel_ned_m_s = rng.normal(0, 1, (n, 3)) * (pos[:, 2:] < 0)
    params = PhysicalParams(
        mass_kg=rng.uniform(0.3, 2.0, n),
        drag_n_s_m=rng.uniform(0, 0.3, n),
        hover_thrust=rng.uniform(0.3, 0.7, n),
        attitude_tau_s=rng.uniform(0.03, 0.2, n),
        att_p=rng.uniform(1, 8, (n, 3)),
        max_rate_rad_s=rng.uniform(0.5, 4, (n, 3)),
        wind_ned_m_s=rng.normal(0, 2, (n, 3)),
        paper_disturbance=rng.random(n) < 0.5,
    )
    return state, params, rng.random(n) < 0.3


def _commands(rng: np.random.Generator, n: int) -> ActuatorCommands:
    cmd = ActuatorCommands.idle(n)
    cmd.q_sp[:] = quaternion.normalize(rng.normal(0, 1, (n, 4)) * rng.uniform(0, 0.3, (n, 1))
                                       + [1.0, 0, 0, 0])  # fmt: skip
    cmd.rate_ff_body_rad_s[:] = rng.normal(0, 0.5, (n, 3)) * (rng.random((n, 1)) < 0.5)
    cmd.attitude_enabled[:] = rng.random(n) < 0.8
    cmd.thrust_sp[:] = rng.uniform(-0.2, 1.2, n)
    cmd.motors_on[:] = rng.random(n) < 0.85
    return cmd


def _fields(s: FleetState) -> list[np.ndarray]:
    return [s.pos_ned_m, s.vel_ned_m_s, s.q_body_to_ned, s.rate_body_rad_s, s.thrust_n]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_tuned_step_matches_the_textbook_step(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    state, params, first_order = _fleet(rng, n)
    expected = copy.deepcopy(state)
    physics = RigidBodyPhysics(state, params, first_order)
    for k in range(400):
        if k % 8 == 0:
            cmd = _commands(rng, n)
        physics.step(cmd, k * DT, DT)
        ref.step(expected, params, first_order, cmd, k * DT, DT)
        assert np.array_equal(state.on_ground, expected.on_ground)
        for got, want in zip(_fields(state), _fields(expected), strict=True):
            np.testing.assert_array_equal(got, want)  # the same bits, not merely close


@given(st.lists(st.floats(-1e-7, 1e-7) | st.floats(-3, 3) | st.just(0.0), min_size=3, max_size=3))
def test_rotation_vector_maps_match_the_textbook_ones(r: list[float]) -> None:
    rotvec = np.array([r])
    q = rotations.from_rotation_vector(rotvec)
    np.testing.assert_allclose(q, ref.from_rotation_vector(rotvec), rtol=0, atol=1e-15)
    np.testing.assert_allclose(rotations.to_rotation_vector(q), ref.to_rotation_vector(q),
                               rtol=0, atol=1e-15)  # fmt: skip
