"""The transit guard on real PX4 (the guard's geometry and the unguarded twin are tested on the
mock, tests/gcs/flight/test_transit_guard_flight.py): five PX4 SIH instances fly the generated
two-cluster, one-follower mission with l1 and f1_1 spawned so that, after PX4's take-off, each
flies head-on along the north axis through the other's path to its start point at one height
(l1 north from 3 m south of its start, f1_1 south past l1's start to its own, 1.5 m south).
PX4 flies the velocities the guard sends in OFFBOARD; the two stay the mission's
min_separation_m apart on their estimates and both reach their start points. (With the
single-integrator rows, before the rows looked one velocity lag ahead, they came 0.21-1.05 m
apart in nine flights, 0.121 m unguarded, 2026-12-18: docs/safety.md.)"""

from __future__ import annotations

import json
import logging
from collections import defaultdict

import numpy as np
import pytest
from px4_flight_kit import fly_recorded_on_px4, generated_mission

from gcs.record.reader import read_messages

pytestmark = pytest.mark.timeout(240)
log = logging.getLogger(__name__)

SPAWNS_NED_M = {
    "l1": (-3.0, 0.0, 0.0),
    "f1_1": (1.5, 0.0, 0.0),
    "f2_1": (3.0, 0.0, 0.0),
}  # f2_1: out of f1_1's way
TRANSIT = {"goto_start", "ready"}


@pytest.fixture(scope="module")
def flown(px4_sih_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("px4-transit")
    mission, text = generated_mission(folder, clusters=2, followers=1)
    return (mission, *fly_recorded_on_px4(mission, text, folder, px4_sih_dir, duration_s=6.0,
                                          spawn_ned_m=SPAWNS_NED_M))  # fmt: skip


def closest_in_transit(path, a: str, b: str) -> float:
    """The closest the two came, on their estimates, in periods both flew to their points."""
    by_t: dict[float, dict[str, tuple[str, list[float]]]] = defaultdict(dict)
    for m in read_messages(path):
        for name in (a, b):
            if m.topic == f"/vehicle/{name}/telemetry":
                d = json.loads(m.data)
                if d["pos_ned_m"] is not None:
                    by_t[d["t_s"]][name] = (d["phase"], d["pos_ned_m"])
    both = [p for p in by_t.values() if len(p) == 2 and {p[a][0], p[b][0]} <= TRANSIT]
    assert both, "the two never flew to their points together: the test could not fail"
    return min(float(np.linalg.norm(np.subtract(p[a][1], p[b][1]))) for p in both)


def test_on_px4_two_aircraft_sent_head_on_stay_apart_and_reach_their_start_points(flown):
    mission, result, summary, path = flown
    transit = summary["transit_guard"]
    assert transit["periods"].get("l1", 0) > 0 and transit["periods"].get("f1_1", 0) > 0, transit
    closest = closest_in_transit(path, "l1", "f1_1")
    log.info("l1/f1_1 closest in transit on the estimates: %.3f m", closest)
    assert closest >= mission.safety.min_separation_m, closest
    assert result.mission_start_s is not None  # both reached their start points
    assert set(result.phases.values()) == {"done"}, result.phases
