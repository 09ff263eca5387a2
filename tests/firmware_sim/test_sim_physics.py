"""The physics backend alone: equation (2.1), ground contact, disturbance, attitude models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.physics import ActuatorCommands, FleetState, PhysicalParams, RigidBodyPhysics
from firmware_sim.physics.disturbance import paper_disturbance_ned_m_s2
from flightmath import quaternion
from flightmath.frames import paper_to_ned

DT = 0.0025
G = 9.81


def _physics(n: int = 1, down_m: float = -10.0, first_order: bool = False, **params):
    state = FleetState.at_rest(np.tile([0.0, 0.0, down_m], (n, 1)), np.zeros(n))
    defaults = dict(
        mass_kg=np.full(n, 0.468), drag_n_s_m=np.full(n, 0.1), hover_thrust=np.full(n, 0.5),
        attitude_tau_s=np.full(n, 0.08), att_p=np.tile([6.5, 6.5, 2.8], (n, 1)),
        max_rate_rad_s=np.tile(np.deg2rad([220.0, 220.0, 200.0]), (n, 1)),
        wind_ned_m_s=np.zeros((n, 3)), paper_disturbance=np.zeros(n, bool),
    )
    defaults.update(params)
    return RigidBodyPhysics(state, PhysicalParams(**defaults), np.full(n, first_order))


def _commands(q: np.ndarray, thrust: float, n: int = 1) -> ActuatorCommands:
    cmd = ActuatorCommands.idle(n)
    cmd.q_sp[:] = q
    cmd.thrust_sp[:] = thrust
    cmd.motors_on[:] = True
    return cmd


def _run(physics: RigidBodyPhysics, cmd: ActuatorCommands, seconds: float) -> None:
    for k in range(round(seconds / DT)):
        physics.step(cmd, k * DT, DT)


def test_hover_thrust_balances_gravity_and_full_thrust_is_g_over_hover() -> None:
    physics = _physics()
    _run(physics, _commands(np.array([1.0, 0, 0, 0]), 0.5), 2.0)
    assert physics.state.pos_ned_m[0] == pytest.approx([0, 0, -10.0], abs=1e-9)
    physics = _physics()
    physics.step(_commands(np.array([1.0, 0, 0, 0]), 1.0), 0.0, DT)
    # m a = thrust + m g - K v with thrust = m g / hover = 2 m g: a = -g (upwards) at v = 0.
    assert physics.state.vel_ned_m_s[0, 2] / DT == pytest.approx(-G, rel=1e-9)


def test_mass_and_drag_set_the_terminal_velocity_in_wind() -> None:
    wind = np.array([[2.0, -1.0, 0.0]])
    physics = _physics(wind_ned_m_s=wind)
    _run(physics, _commands(np.array([1.0, 0, 0, 0]), 0.5), 30.0)  # 6.4 time constants m/K
    # Level and hovering, drag alone acts horizontally: the vehicle ends up moving with the air.
    assert physics.state.vel_ned_m_s[0] == pytest.approx(wind[0], abs=5e-3)


def test_never_below_ground_and_rests_level() -> None:
    physics = _physics(down_m=-5.0)
    tilted = quaternion.from_euler(0.3, 0.0, 0.5)
    _run(physics, _commands(tilted, 0.0), 3.0)
    s = physics.state
    assert s.pos_ned_m[0, 2] == 0.0 and s.on_ground[0]
    roll, pitch, yaw = quaternion.to_euler(s.q_body_to_ned[0])
    assert (roll, pitch) == (0.0, 0.0) and 0.0 < yaw <= 0.5  # heading kept, tilt removed
    assert np.all(s.vel_ned_m_s == 0.0)


def test_a_vehicle_at_rest_stays_put_in_wind_and_disturbance() -> None:
    physics = _physics(down_m=0.0, wind_ned_m_s=np.array([[3.0, 1.0, 0.0]]),
                       paper_disturbance=np.ones(1, bool))
    _run(physics, ActuatorCommands.idle(1), 2.0)
    assert physics.state.pos_ned_m[0].tolist() == [0.0, 0.0, 0.0]


def test_paper_disturbance_is_converted_from_the_paper_frame() -> None:
    for t in (0.0, 0.4, 1.3):
        d_paper = [0.001 * np.sin(2 * t), 0.003 * np.sin(3 * t), 0.004 * np.cos(5 * t)]
        assert paper_disturbance_ned_m_s2(t) == pytest.approx(paper_to_ned(d_paper))
    assert paper_disturbance_ned_m_s2(0.0) == pytest.approx([0.0, 0.0, -0.004])


def test_px4_attitude_loop_tracks_a_step_within_rate_limits() -> None:
    physics = _physics()
    target = quaternion.from_euler(0.0, 0.0, np.pi * 0.9)
    cmd = _commands(target, 0.5)
    max_rate = 0.0
    for k in range(round(3.0 / DT)):
        physics.step(cmd, k * DT, DT)
        max_rate = max(max_rate, abs(physics.state.rate_body_rad_s[0, 2]))
    assert max_rate <= np.deg2rad(200.0) + 1e-9
    assert max_rate == pytest.approx(np.deg2rad(200.0), rel=0.01)  # the limit was reached
    yaw = quaternion.to_euler(physics.state.q_body_to_ned[0])[2]
    assert yaw == pytest.approx(np.pi * 0.9, abs=0.01)


def test_first_order_attitude_model_has_its_time_constant() -> None:
    tau = 0.1
    physics = _physics(first_order=True, attitude_tau_s=np.full(1, tau))
    cmd = _commands(quaternion.from_euler(0.2, 0.0, 0.0), 0.5)
    _run(physics, cmd, tau)
    roll = quaternion.to_euler(physics.state.q_body_to_ned[0])[0]
    assert roll == pytest.approx(0.2 * (1 - np.exp(-1)), rel=0.02)


def test_vectorised_rows_are_independent_and_deterministic() -> None:
    q = np.stack([quaternion.from_euler(0.1 * i, 0.0, 0.0) for i in range(5)])
    runs = []
    for _ in range(2):
        physics = _physics(n=5, paper_disturbance=np.ones(5, bool))
        cmd = ActuatorCommands.idle(5)
        cmd.q_sp[:], cmd.thrust_sp[:], cmd.motors_on[:] = q, 0.55, True
        _run(physics, cmd, 1.0)
        runs.append(physics.state.pos_ned_m.copy())
    assert np.array_equal(runs[0], runs[1])
    single = _physics(n=1, paper_disturbance=np.ones(1, bool))
    _run(single, _commands(q[3], 0.55), 1.0)
    assert np.allclose(single.state.pos_ned_m[0], runs[0][3], atol=1e-12)


@given(st.lists(st.floats(-50, 50), min_size=3, max_size=3),
       st.lists(st.floats(-10, 10), min_size=3, max_size=3), st.floats(0.2, 0.8))
def test_position_controller_respects_tilt_and_thrust_limits(pos_err, vel, hover) -> None:
    from firmware_sim.autopilot import position_control as pc

    tilt = np.deg2rad(35.0)
    targets = pc.PositionTargets(np.array([pos_err]), np.full((1, 3), np.nan), np.zeros(1))
    limits = pc.VelocityLimits(np.full(1, 5.0), np.full(1, 3.0), np.full(1, 1.5), np.full(1, tilt))
    q, thrust, integ = pc.control(np.zeros((1, 3)), np.array([vel]), np.zeros((1, 3)), targets, limits,
                                  np.zeros((1, 3)), np.full(1, hover), 0.02)
    body_z = quaternion.rotate(q, [0.0, 0.0, 1.0])[0]
    assert np.arccos(np.clip(body_z[2], -1, 1)) <= tilt + 1e-6  # tilt from the down axis
    assert pc.THRUST_MIN <= thrust[0] <= pc.THRUST_MAX
    assert np.all(np.abs(integ) <= pc.INTEGRATOR_LIMIT_M_S2)
    vel_sp = pc.velocity_setpoint(np.zeros((1, 3)), targets, limits)[0]
    assert np.hypot(*vel_sp[:2]) <= 5.0 + 1e-9 and -3.0 <= vel_sp[2] <= 1.5
