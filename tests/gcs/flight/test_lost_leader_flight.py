"""An aircraft lost in flight (simulated power loss): whoever steers by it lands, the rest fly on
(gcs.flight.lost_leaders)."""

import asyncio

import numpy as np

from gcs.control.hierarchy import build_hierarchy
from gcs.flight.free_ports import free_port_run
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")
CLUSTER = {c.leader: {f.name for f in c.followers} for c in MISSION.clusters}
H = build_hierarchy(MISSION)


def _fly(kill):
    opts = FlyOptions(
        MISSION, duration_s=12.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, kill_at_s=kill,
    )  # fmt: skip
    return asyncio.run(fly(opts))


def _landed_at(result, names):
    """Mission time at which the trace last has each aircraft (then it left the formation)."""
    tr = result.trace

    def rows(n):
        if n == "l0":
            return tr.l0_pos_m
        if n in H.leader_names:
            return tr.leader_pos_m[:, H.leader_names.index(n)]
        return tr.follower_pos_m[:, H.follower_names.index(n)]

    return {n: float(tr.t_s[~np.isnan(rows(n)[:, 0])][-1]) for n in names}


def test_a_lost_cluster_leaders_followers_land_and_the_others_fly_on():
    result = _fly({"l1": 3.0})
    assert result.phases["l1"] == "lost"
    assert all(p == "done" for n, p in result.phases.items() if n != "l1")
    left = _landed_at(result, CLUSTER["l1"])
    stayed = _landed_at(result, set(MISSION.agent_names) - CLUSTER["l1"] - {"l1"})
    # lost after 3 s of silence: its followers leave the formation then, the others at the end
    assert all(6.0 <= t < 7.5 for t in left.values()), left
    assert all(t > 11.5 for t in stayed.values()), stayed


def test_losing_l0_lands_the_whole_formation():
    result = _fly({"l0": 3.0})
    assert result.phases["l0"] == "lost"
    assert all(p == "done" for n, p in result.phases.items() if n != "l0")
    left = _landed_at(result, set(MISSION.agent_names) - {"l0"})
    assert all(6.0 <= t < 7.5 for t in left.values()), left
