"""The geofence's breach on real PX4 (bending and both actions are tested on the mock in
lockstep, tests/gcs/flight/test_geofence_flight.py): three PX4 SIH instances (l0, l1, l2) fly the
generated two-cluster mission under a ceiling of 12.5 m, bending off. In that formation l1 flies
1 m above l0 and l2 1 m below it, so as the formation climbs (0.2 m/s) l1 crosses some 5 s before
l0 and lands alone (no follower steers by it) while l0 and l2, its neighbour, fly on; l0, which
steers everyone, crosses later or the mission ends first, and its breach lands the fleet. Each
with a log line and an event in the record.

Why two clusters: with one, (2.3) puts the formation's centre, its one leader, on l0, and the
guard alone keeps l1 off it, at 0.55 m in whatever direction the flight gives; on 2026-12-18 in
CI that was level with l0, and both crossed in one period."""

from __future__ import annotations

import dataclasses
import json

import pytest
from px4_flight_kit import fly_recorded_on_px4, generated_mission

from gcs.flight.objectives import failed_objectives
from gcs.record.reader import read_messages

pytestmark = pytest.mark.timeout(240)

CEILING_M = 12.5  # above the site: l0 starts at 10 m, l1 at 11.3 m and flies 1 m above l0
DURATION_S = 20.0


@pytest.fixture(scope="module")
def flown(px4_sih_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("px4-geofence")
    generated, text = generated_mission(folder, clusters=2, followers=0)
    fence = dataclasses.replace(generated.geofence, ceiling_m=CEILING_M, bend=False)
    mission = dataclasses.replace(generated, geofence=fence)
    result, summary, path = fly_recorded_on_px4(mission, text, folder, px4_sih_dir, duration_s=DURATION_S)
    return mission, result, summary, path


def test_on_px4_a_crossing_leader_lands_alone_and_l0_crossing_lands_everyone(flown):
    mission, result, summary, path = flown
    breaches = {name: t for name, (t, _) in summary["geofence_breaches"].items()}
    assert "l1" in breaches, "l1 never crossed the ceiling: the test could not fail"
    assert "l1 crossed the geofence" in failed_objectives(mission, summary)
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    assert {e["vehicle"] for e in events if e["kind"] == "geofence_breach"} == set(breaches)
    lands = {e["detail"]: e["data"].get("vehicles") for e in events if e["kind"] == "land"}
    assert lands.get("l1 crossed the geofence") == ["l1"], lands  # it alone: no follower steers by it
    phases = [e for e in events if e["kind"] == "phase"]
    # out of the mission: to landing, or first clearing (an aircraft above another moves aside)
    landing_at = {e["vehicle"]: e["t_s"] for e in phases if e["detail"].startswith("mission -> ")}
    assert landing_at["l1"] - breaches["l1"] < 0.1 < landing_at["l2"] - breaches["l1"], (landing_at, breaches)
    tr, start = result.trace, result.mission_start_s or 0.0
    if "l0" in breaches:  # it steers everyone: its breach, not l1's, landed it and ended the mission
        assert breaches["l1"] < breaches["l0"] <= landing_at["l0"], (landing_at, breaches)
        assert "l0 crossed the geofence" in lands and tr.t_s[-1] + start <= breaches["l0"] + 0.5, lands
    else:  # it flew on to the mission's end
        assert landing_at["l0"] > breaches["l1"] and tr.t_s[-1] > DURATION_S - 1.0, (landing_at, breaches)
    assert set(result.phases.values()) == {"done"}, result.phases
