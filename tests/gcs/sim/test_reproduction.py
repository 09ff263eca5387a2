"""Section 5 in the ideal model: finite-time beats PD; the formation matches Δ."""

import numpy as np
import pytest

from gcs.control.hierarchy import build_hierarchy
from gcs.mission import load_mission
from gcs.sim.ideal import Scenario, simulate_ideal
from gcs.sim.run import run_ideal

MISSION = load_mission("triangle")
DURATION_S = 25.0  # PD settles to 1 mm by ~18.5 s


@pytest.fixture(scope="module", params=[True, False], ids=["disturbance", "no-disturbance"])
def both_laws(request):
    return {
        law: run_ideal(MISSION, Scenario(law, "reference", request.param, DURATION_S))
        for law in ("finite-time", "pd")
    }


@pytest.mark.parametrize("threshold", ["0.01", "0.001"])
def test_finite_time_settles_strictly_earlier_than_pd(both_laws, threshold):
    ft = both_laws["finite-time"]["settle_time_s"][threshold]
    pd = both_laws["pd"]["settle_time_s"][threshold]
    assert ft is not None, "finite-time never settled"
    assert pd is None or ft < pd


def test_adaptive_gain_and_bounds_hold(both_laws):
    for summary in both_laws.values():
        assert summary["min_beta"] >= 1.0
        assert summary["leader_accel_bound_ratio"] <= 1.0
        assert summary["follower_input_max"] <= MISSION.follower_gains.upsilon


def test_formation_geometry_matches_delta_after_settling():

    trace = simulate_ideal(MISSION, Scenario("finite-time", "reference", True, duration_s=16.0))
    h = build_hierarchy(MISSION)
    late = trace.t_s >= 13.0
    rel = trace.leader_pos_m[late][:, :, None] - trace.leader_pos_m[late][:, None, :]
    want = h.offsets_m[:, None] - h.offsets_m[None, :]
    assert np.abs(rel - want).max() < 1e-3
    centroid = trace.leader_pos_m[late].mean(axis=1)
    assert np.abs(centroid - trace.l0_pos_m[late]).max() < 1e-3
