"""The transit phases' velocity barrier (gcs.control.transit_guard), on single integrators and
on the first-order lag PX4's velocity answer is."""

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.control.transit_guard import TransitParams, transit_velocities

P = TransitParams(barrier_m=0.55, gamma_1_s=2.0, range_m=5.0)


def _fly(
    pos, targets, guarded, dt=0.02, steps=1500, lag_s=0.0, moving=None, vel=None, params=P, unchanged=None
):
    """Single integrators fly the guard's velocities (or v_nom, where unchanged; `unchanged`:
    the velocity an autopilot flies its position setpoint with instead); `moving`: an unguarded
    aircraft's fixed velocity. The closest pair, the final positions."""
    pos = np.array(pos, float)
    vel = np.zeros_like(pos) if vel is None else np.array(vel, float)
    targets = np.array(targets, float)
    closest = np.inf
    for _ in range(steps):
        r = transit_velocities(params, pos, vel, targets, np.array(guarded))
        wanted = r.vel_m_s.copy()
        if unchanged is not None:
            wanted[~r.changed] = unchanged(pos, targets)[~r.changed]
        if moving is not None:
            for i, v in moving.items():
                wanted[i] = v
        vel = vel + (wanted - vel) * (1.0 if lag_s == 0 else min(1.0, dt / lag_s))
        pos = pos + vel * dt
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.eye(len(pos)) * 1e9
        closest = min(closest, d.min())
    return closest, pos


def test_aircraft_far_apart_fly_their_position_setpoints():
    pos = np.array([[0.0, 0.0, -10.0], [0.0, 3.0, -10.0]])
    targets = pos + [[1.0, 0, 0], [-1.0, 0, 0]]
    r = transit_velocities(P, pos, np.zeros((2, 3)), targets, np.array([True, True]))
    assert not r.changed.any() and not r.infeasible.any()


def test_two_aircraft_flying_head_on_pass_each_other_apart():
    """Swapped ends of a 3 m line at one height: without the guard they meet at its middle."""
    a, b = [0.0, 0.0, -10.0], [0.0, 3.0, -10.0]
    closest, final = _fly([a, b], [b, a], [True, True], lag_s=0.2)
    assert closest >= P.barrier_m - 0.05, closest
    assert np.allclose(final, [b, a], atol=0.05), final  # and neither stopped face to face
    unguarded, _ = _fly([a, b], [b, a], [False, False], moving={0: [0, 1.0, 0], 1: [0, -1.0, 0]}, steps=150)
    assert unguarded < 0.1  # the twin: the same paths, unfiltered, collide


def test_aircraft_flying_at_px4s_speed_with_its_lag_are_slowed_in_time():
    """PX4 flies a position setpoint 3 m away at up to 2.2 m/s (MPC_XY_P 0.95) and answers a
    velocity setpoint like a lag of ~0.5 s (docs/px4-conformance.md). Two such, head-on from
    6 m apart at that speed: the rows one lag ahead keep them apart; the single-integrator
    rows (τ = 0) tell them to slow down too late."""
    a, b = [0.0, 0.0, -10.0], [0.0, 6.0, -10.0]

    def px4(pos, targets):  # its position controller: P, capped as it flew (the conformance rows)
        v = 0.95 * (targets - pos)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        return np.where(speed > 2.2, v * 2.2 / np.maximum(speed, 1e-9), v)

    start = dict(vel=[[0, 2.2, 0], [0, -2.2, 0]], lag_s=0.5, unchanged=px4)
    closest, final = _fly([a, b], [b, a], [True, True], **start)
    assert closest >= P.barrier_m - 0.05, closest
    assert np.allclose(final, [b, a], atol=0.1), final
    single = dataclasses.replace(P, response_s=0.0)
    late, _ = _fly([a, b], [b, a], [True, True], params=single, **start)
    assert late < P.barrier_m - 0.1, late


def test_a_holding_aircraft_moves_out_of_the_way_of_one_not_guarded():
    """l1 holds its point; another aircraft, flown by its autopilot (taking off, landing), comes
    straight at it at 0.5 m/s: the holder gives way, the pair stays apart."""
    holder, intruder = [0.0, 0.0, -10.0], [0.0, 3.0, -10.0]
    closest, final = _fly(
        [holder, intruder], [holder, intruder], [True, False], moving={1: [0, -0.5, 0]}, steps=600, lag_s=0.2
    )
    assert closest >= P.barrier_m - 0.05, closest
    assert final[1][1] < -1.0  # the intruder went through the holder's point, which stood aside


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(*[st.floats(-3, 3)] * 3), min_size=2, max_size=6),
    st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=6, max_size=6),
    st.lists(st.booleans(), min_size=6, max_size=6),
)
def test_every_changed_velocity_keeps_every_row_inside_the_box(points, vels, guarded):
    pos = np.array(points)
    n = len(pos)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.eye(n) * 1e9
    if d.min() < P.barrier_m:
        return  # the rows hold from outside the barrier on
    vel = np.array(vels[:n])
    g = np.array(guarded[:n])
    r = transit_velocities(P, pos, vel, np.zeros((n, 3)), g)
    assert not r.changed[~g].any()
    for i in np.flatnonzero(r.changed & ~r.infeasible):
        v = r.vel_m_s[i]
        assert np.all(np.abs(v) <= P.speed_max_m_s + 1e-9)
        for j in range(n):
            if j == i or d[i, j] >= P.range_m:
                continue
            nrm = (pos[i] - pos[j]) / d[i, j]
            room = P.gamma_1_s * (d[i, j] - P.barrier_m + P.response_s * nrm @ (vel[i] - vel[j]))
            floor = -room / 2 if g[j] else nrm @ vel[j] - room
            assert nrm @ v >= floor - 1e-6
