"""The compiled physics step (numba) keeps to the numpy step it replaces: the same ground contact
in every step and the same state within float tolerance, over long flights of mixed fleets
(airborne and resting, both attitude models, rate-only and motors-off rows, thrust outside 0..1,
disturbance on and off)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_sim_physics_equivalence import DT, _commands, _fields, _fleet

from firmware_sim.config import FleetConfig
from firmware_sim.physics import RigidBodyPhysics, make_physics
from firmware_sim.physics.compiled import CompiledRigidBodyPhysics, _step_kernel, warm_up

STEPS = 4000  # 10 s of flight at 400 Hz


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 24))
def test_compiled_step_keeps_to_the_numpy_step_over_a_long_flight(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    state, params, first_order = _fleet(rng, n)
    other = copy.deepcopy(state)
    numpy_step = RigidBodyPhysics(state, params, first_order)
    compiled = CompiledRigidBodyPhysics(other, params, first_order)
    for k in range(STEPS):
        if k % 8 == 0:
            cmd = _commands(rng, n)
        numpy_step.step(cmd, k * DT, DT)
        compiled.step(cmd, k * DT, DT)
        np.testing.assert_array_equal(other.on_ground, state.on_ground, err_msg=f"step {k}")
    for got, want in zip(_fields(other), _fields(state), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_a_different_step_would_be_seen() -> None:
    """The comparison above can fail: a kernel given another time step drifts well beyond it."""
    rng = np.random.default_rng(7)
    state, params, first_order = _fleet(rng, 6)
    other = copy.deepcopy(state)
    numpy_step = RigidBodyPhysics(state, params, first_order)
    compiled = CompiledRigidBodyPhysics(other, params, first_order)
    cmd = _commands(rng, 6)
    for k in range(400):
        numpy_step.step(cmd, k * DT, DT)
        compiled.step(cmd, k * DT, DT * (1 + 1e-6))
    assert not np.allclose(other.pos_ned_m, state.pos_ned_m, rtol=1e-9, atol=1e-9)


def test_the_warm_up_leaves_the_kernel_compiled() -> None:
    warm_up()
    assert _step_kernel.signatures  # a flight's first step calls it, it does not compile it


def test_the_backend_is_chosen_by_name_and_a_wrong_name_is_refused() -> None:
    state, params, first_order = _fleet(np.random.default_rng(0), 2)
    assert isinstance(make_physics("compiled", state, params, first_order), CompiledRigidBodyPhysics)
    assert isinstance(make_physics("numpy", state, params, first_order), RigidBodyPhysics)
    with pytest.raises(ValueError, match="physics must be one of numpy, compiled, not 'fortran'"):
        FleetConfig(physics="fortran")  # type: ignore[arg-type]
