from gcs.control.hierarchy import build_hierarchy
from gcs.flight.lost_leaders import dependents
from gcs.mission import load_mission

MISSION = load_mission("triangle")
H = build_hierarchy(MISSION)


def test_losing_l0_lands_everyone_else():
    assert set(dependents("l0", "l0", H)) == set(MISSION.agent_names) - {"l0"}


def test_losing_a_cluster_leader_lands_its_followers_only():
    for cluster in MISSION.clusters:
        assert set(dependents(cluster.leader, "l0", H)) == {f.name for f in cluster.followers}


def test_losing_a_follower_lands_nobody():
    assert all(dependents(f, "l0", H) == () for f in H.follower_names)
