"""Each agent, seeing only its neighbours, computes exactly the fleet-wide vectorised law."""

import numpy as np
import pytest

from gcs.agents.controllers import build_agents
from gcs.agents.kinematics import Kinematics, MissionFrame, NeighbourState
from gcs.control.follower_law import follower_adaptive_law, initial_alpha, riccati_gain
from gcs.control.hierarchy import build_hierarchy
from gcs.control.leader_law import leader_formation_input
from gcs.mission import load_mission

MISSION = load_mission("triangle")
H = build_hierarchy(MISSION)


@pytest.mark.parametrize("law", ["finite-time", "pd"])
def test_agents_match_the_vectorised_laws(law):
    rng = np.random.default_rng(7)
    names = MISSION.agent_names
    pos = {n: rng.normal(size=3) for n in names}
    vel = {n: rng.normal(size=3) for n in names}
    u0 = rng.normal(size=3)
    agents = build_agents(MISSION, H, law)

    published = {n: NeighbourState(pos[n], vel[n], u0 if n == "l0" else np.zeros(3)) for n in names}
    out = {}
    for name, agent in agents.items():
        visible = {k: published[k] for k in agent.neighbours}
        out[name] = agent.command(0.0, Kinematics(pos[name], vel[name]), visible).u_m_s2

    gains = MISSION.gains_for(law)
    lp = np.stack([pos[n] for n in H.leader_names])
    lv = np.stack([vel[n] for n in H.leader_names])
    want = leader_formation_input(
        lp, lv, H.leader_edges, H.b, H.offsets_m, H.formation_center_m, pos["l0"], vel["l0"], u0, gains
    )
    assert np.allclose(np.stack([out[n] for n in H.leader_names]), want)

    fg = MISSION.follower_gains
    fv = np.stack([vel[n] for n in H.follower_names])
    n = len(fv)
    cmd = follower_adaptive_law(
        fv,
        lv[H.leader_of_follower],
        H.follower_edges,
        H.d,
        initial_alpha(fg, n),
        np.full(n, fg.beta0),
        riccati_gain(MISSION.vehicle.drag_per_mass_1_s, fg.zeta, fg.iota),
        fg,
    )
    assert np.allclose(np.stack([out[n] for n in H.follower_names]), cmd.u_sat_m_s2)


def test_agents_only_listen_to_graph_neighbours():
    agents = build_agents(MISSION, H, "finite-time")
    assert agents["l0"].neighbours == ()
    assert set(agents["l1"].neighbours) == {"l2", "l0"}
    assert set(agents["l2"].neighbours) == {"l1", "l3", "l0"}
    assert set(agents["f6"].neighbours) == {"f5", "f7", "l3"}


def test_mission_frame_round_trip():
    frame = MissionFrame(10.0)
    k = frame.from_ned(np.array([1.0, 2.0, -10.0]), np.array([0.5, 0.0, -1.0]))
    assert np.allclose(k.pos_m, [2.0, 1.0, 0.0]) and np.allclose(k.vel_m_s, [0.0, 0.5, 1.0])
    assert np.allclose(frame.to_ned(k.pos_m), [1.0, 2.0, -10.0])


def test_a_missing_peer_contributes_nothing_and_a_missing_leader_is_held():
    agents = build_agents(MISSION, H, "finite-time")
    l2 = agents["l2"]
    rng = np.random.default_rng(3)
    own = Kinematics(rng.normal(size=3), rng.normal(size=3))
    l0 = NeighbourState(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
    l1 = NeighbourState(rng.normal(size=3), rng.normal(size=3), np.zeros(3))
    cut = build_agents(MISSION, H, "finite-time")["l2"]
    with_l1 = l2.command(0.0, own, {"l0": l0, "l1": l1})
    stale_l1 = NeighbourState(l1.pos_m, l1.vel_m_s, l1.u_m_s2, stale=True)
    without_l1 = cut.command(0.0, own, {"l0": l0, "l1": stale_l1})
    assert not np.allclose(with_l1.u_m_s2, without_l1.u_m_s2)
    # l3 absent in both calls; l1 absent: the same as l2 seeing l1 exactly in formation.
    in_formation = NeighbourState(own.pos_m - H.offsets_m[1] + H.offsets_m[0], own.vel_m_s, np.zeros(3))
    assert np.allclose(without_l1.u_m_s2, l2.command(0.0, own, {"l0": l0, "l1": in_formation}).u_m_s2)
    # l0 goes missing: the last l0 state is held.
    held = l2.command(0.0, own, {"l1": in_formation})
    assert np.allclose(held.u_m_s2, without_l1.u_m_s2)


def test_followers_in_one_law_call_command_exactly_what_each_would_alone():
    from gcs.agents.controllers import FollowerAgent, follower_commands

    rng = np.random.default_rng(11)
    alone = build_agents(MISSION, H, "finite-time")
    batched = build_agents(MISSION, H, "finite-time")
    names = [n for n, a in alone.items() if isinstance(a, FollowerAgent)]
    for tick in range(4):  # α and β integrate across ticks; a stale neighbour now and then
        t_s = 0.02 * tick
        own = {n: Kinematics(rng.normal(size=3), rng.normal(size=3)) for n in names}
        seen = {
            n: {k: NeighbourState(rng.normal(size=3), rng.normal(size=3), np.zeros(3), t_s,
                                  stale=bool(rng.random() < 0.3)) for k in alone[n].neighbours}
            for n in names
        }  # fmt: skip
        one_call = follower_commands([batched[n] for n in names], t_s, own, seen)
        for n in names:
            want = alone[n].command(t_s, own[n], seen[n])
            assert np.array_equal(one_call[n].u_m_s2, want.u_m_s2), (tick, n)
            assert one_call[n].internals["beta"] == want.internals["beta"]
            assert np.array_equal(one_call[n].internals["alpha"], want.internals["alpha"])


@pytest.mark.parametrize("law", ["finite-time", "pd"])
def test_leaders_in_one_law_call_command_exactly_what_each_would_alone(law):
    from gcs.agents.controllers import LeaderAgent, leader_commands

    rng = np.random.default_rng(5)
    alone = build_agents(MISSION, H, law)
    batched = build_agents(MISSION, H, law)
    names = [n for n, a in alone.items() if isinstance(a, LeaderAgent)]
    for tick in range(4):  # stale neighbours and a missing l0 now and then: held states differ
        t_s = 0.02 * tick
        own = {n: Kinematics(rng.normal(size=3), rng.normal(size=3)) for n in names}
        seen = {
            n: {k: NeighbourState(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), t_s,
                                  stale=bool(rng.random() < 0.3))
                for k in alone[n].neighbours if tick == 0 or k != "l0" or rng.random() < 0.5}
            for n in names
        }  # fmt: skip
        one_call = leader_commands([batched[n] for n in names], t_s, own, seen)
        for n in names:
            want = alone[n].command(t_s, own[n], seen[n])
            assert np.array_equal(one_call[n].u_m_s2, want.u_m_s2), (tick, n)
            for key, value in want.internals.items():
                assert np.array_equal(one_call[n].internals[key], value), (tick, n, key)
