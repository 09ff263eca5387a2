"""The geofence in the full loop (lockstep, the paper's model): the triangle climbs 0.2 m/s, so
a ceiling 4 m above the formation origin is met at mission time ~15 s. Bent, nobody crosses it;
not bent, whoever crosses lands with whoever steers by it (or everyone, `land_all`)."""

import asyncio
import dataclasses

import numpy as np
import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.model import GeofenceConfig

BASE = load_mission("triangle")
CEILING_M = 14.0  # above the site; the formation origin is 10 m up, l1 1 m above it


def _fly(**fence):
    mission = dataclasses.replace(BASE, geofence=GeofenceConfig(enabled=True, ceiling_m=CEILING_M, **fence))
    opts = FlyOptions(
        mission, duration_s=22.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    return mission, result, flight_summary(mission, result, None, "ideal-mock")


def _highest_m(result):
    tr = result.trace
    z = np.concatenate([tr.l0_pos_m[:, None, 2], tr.leader_pos_m[..., 2], tr.follower_pos_m[..., 2]], axis=1)
    return float(np.nanmax(z)) + BASE.formation_origin_alt_m


def test_a_predicted_breach_is_bent_inward_and_nobody_crosses():
    _, result, summary = _fly()
    assert summary["geofence_breaches"] == {}
    assert _highest_m(result) <= CEILING_M
    assert summary["separation_guard"]["intervention_ticks"] > 0
    assert set(result.phases.values()) == {"done"}


@pytest.fixture(scope="module")
def unbent():
    return _fly(bend=False)


def test_without_bending_the_aircraft_that_crosses_lands_with_its_followers(unbent):
    mission, result, summary = unbent
    assert _highest_m(result) > CEILING_M  # the test can fail: it really crossed
    crossed = set(summary["geofence_breaches"])
    assert "l1" in crossed
    assert any(line == "l1 crossed the geofence" for line in failed_objectives(mission, summary))
    followers = {f.name for f in mission.clusters[0].followers}
    tr = result.trace
    flew_on = [i for i, n in enumerate(("l2", "l3")) if n not in crossed]
    # the other leaders are still in the formation at the end
    assert flew_on and all(not np.isnan(tr.leader_pos_m[-1, i + 1, 0]) for i in flew_on)
    assert set(result.phases.values()) == {"done"} and followers <= set(result.phases)


def test_land_all_lands_the_fleet_at_the_first_breach():
    _, result, summary = _fly(bend=False, breach_action="land_all")
    first = min(t for t, _ in summary["geofence_breaches"].values())
    assert set(result.phases.values()) == {"done"}
    assert result.trace.t_s[-1] + (result.mission_start_s or 0) <= first + 0.1
