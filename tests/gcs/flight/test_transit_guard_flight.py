"""The transit guard in the full loop (lockstep, the mock as PX4 SIH measures): the generated
two-cluster mission with f2_1 and f2_2 spawned on each other's ground spots, so after take-off
each flies 1.5 m at one height straight at the other to reach its start point. Guarded, they
pass each other at the barrier or wider; unguarded (the twin), they meet."""

import asyncio
import dataclasses
import json

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import flight_summary
from gcs.flight.runner import FlyOptions, fleet_plan, fly
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages
from gcs.record.recorder import FlightRecorder

DURATION_S = 8.0  # the formation's objectives are the other tests': this one is the way there


def _fly(folder, guarded: bool):
    (folder / "m.toml").write_text(generate_mission_toml(clusters=2, followers=2))
    mission = load_mission(str(folder / "m.toml"))
    n = len(mission.agent_names)
    opts = FlyOptions(mission, duration_s=DURATION_S, api_base_port=free_port_run(n),
                      fleet_base_port=free_port_run(n), gcs_link=False, separation_guard=guarded)  # fmt: skip
    planned = {p.name: p.spawn_ned_m for p in fleet_plan(opts)}
    swapped = {"f2_1": planned["f2_2"], "f2_2": planned["f2_1"]}
    recorder = FlightRecorder(folder / "f.mcap", {"mission": mission.name}, {})
    try:
        result = asyncio.run(fly(dataclasses.replace(opts, spawn_ned_m=swapped, recorder=recorder)))
    finally:
        recorder.close()
    return mission, result, flight_summary(mission, result, None, "mock"), folder / "f.mcap"


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    return _fly(tmp_path_factory.mktemp("transit-guarded"), guarded=True)


def test_two_aircraft_swapped_on_the_ground_pass_each_other_apart(guarded):
    mission, result, summary, path = guarded
    closest = summary["closest_pair"]
    assert closest["distance_m"] >= mission.safety.min_separation_m, closest  # whole flight
    transit = summary["transit_guard"]
    assert transit["periods"].get("f2_1", 0) > 0 and transit["periods"].get("f2_2", 0) > 0, transit
    assert not transit["infeasible"], transit
    assert result.mission_start_s is not None  # both reached their start points: nobody deadlocked
    assert set(result.phases.values()) == {"done"}, result.phases
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    spells = {e["vehicle"] for e in events if e["kind"] == "transit_guard"}
    assert {"f2_1", "f2_2"} <= spells, spells


def test_unguarded_the_same_two_meet_on_the_way(tmp_path):
    """The twin: the same spawn points with the guards off (the mission's own
    `--no-separation-guard`): the closest pair is the swapped two, on their way, far inside
    the barrier."""
    _, _, summary, _ = _fly(tmp_path, guarded=False)
    closest = summary["closest_pair"]
    assert set(closest["pair"]) == {"f2_1", "f2_2"} and "goto_start" in closest["phases"], closest
    assert closest["distance_m"] < 0.3, closest
