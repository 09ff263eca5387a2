import numpy as np
import pytest

from gcs.agents.kinematics import MissionFrame
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.fence_watch import mission_fence
from gcs.flight.plan import flight_plan
from gcs.flight.preflight_gate import plan_failures
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.sim.ideal import Scenario
from gcs.sim.run import run_ideal


@pytest.mark.parametrize(("clusters", "followers"), [(1, 0), (3, 2), (10, 9), (20, 9)])
def test_generated_missions_load_and_satisfy_assumption_2_1(tmp_path, clusters, followers):
    path = tmp_path / "gen.toml"
    path.write_text(generate_mission_toml(clusters, followers))
    mission = load_mission(str(path))
    assert len(mission.agent_names) == 1 + clusters + clusters * followers
    h = build_hierarchy(mission)  # raises if any augmented Laplacian is not an M-matrix
    if clusters > 1:
        assert np.allclose(h.formation_center_m, 0, atol=1e-9)  # a regular polygon
        d = np.linalg.norm(h.offsets_m[1:] - h.offsets_m[:-1], axis=1)
        assert d.min() >= 1.5 - 1e-9
    else:  # the ring is a point: l1 sits on l0 by (2.3), and the mission says so
        assert np.allclose(h.offsets_m[0] - h.formation_center_m, 0.0)
        assert "One leader" in path.read_text() and mission.safety.separation_guard


def test_generated_mission_flies_in_the_ideal_model(tmp_path):
    path = tmp_path / "gen.toml"
    path.write_text(generate_mission_toml(4, 2))
    summary = run_ideal(load_mission(str(path)), Scenario(duration_s=12.0, dt_s=0.002))
    assert summary["settle_time_s"]["0.05"] is not None


@pytest.mark.parametrize(("clusters", "followers"), [(3, 0), (9, 10), (9, 21), (20, 9)])
def test_a_generated_missions_start_points_pass_its_own_pre_flight_checks(tmp_path, clusters, followers):
    """Its fence holds the whole generated formation (9 x 21 followers stand 31.5 m out: beyond
    the triangle's 20 m fence, the scale benchmark's 199 aircraft never armed)."""
    path = tmp_path / "gen.toml"
    path.write_text(generate_mission_toml(clusters, followers))
    mission = load_mission(str(path))
    fence = mission_fence(mission)
    assert fence is not None
    frame = MissionFrame(mission.formation_origin_alt_m)
    assert plan_failures(flight_plan(mission), mission.safety, fence, frame) == []
