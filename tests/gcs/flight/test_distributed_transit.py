"""The transit guard across agent processes (lockstep, the mock): one cluster, two followers,
one agent process per aircraft, f1_1 and f1_2 spawned on each other's ground spots, so after
take-off each flies 1.5 m at one height straight at the other to reach its start point. Neither
process flies the other: each sees the other only through the states agents publish before the
mission and while they land (gcs.flight.transit_peers: their transit keys). With those states
off, the two came 0.209 m apart in GOTO_START (2026-12-18). After the mission l1 moves aside to
land (CLEARING) beside aircraft of other processes, and its guard acts on them (it did not while
those states crossed only before the mission)."""

from __future__ import annotations

import json
from pathlib import Path

from rich.console import Console

from gcs.flight.distributed_session import run_distributed
from gcs.flight.free_ports import free_port_run, free_tcp_port
from gcs.flight.runner import FlyOptions, fleet_plan
from gcs.flight.session import FlySettings
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages


def test_two_aircraft_of_two_processes_swapped_on_the_ground_pass_each_other_apart(tmp_path: Path):
    mission_path = tmp_path / "four.toml"
    mission_path.write_text(generate_mission_toml(clusters=1, followers=2))
    mission = load_mission(str(mission_path))
    planned = {p.name: p.spawn_ned_m for p in fleet_plan(FlyOptions(mission))}
    record, summary_path = tmp_path / "transit.mcap", tmp_path / "transit.json"
    settings = FlySettings(
        duration_s=4.0, record=record, summary_json=summary_path, api_base_port=free_port_run(4),
        fleet_base_port=free_port_run(4), qgc_link=False,
    )  # fmt: skip
    router = f"tcp/127.0.0.1:{free_tcp_port()}"
    swapped = {"f1_1": planned["f1_2"], "f1_2": planned["f1_1"]}
    run_distributed(Console(), mission, str(mission_path), settings, router, spawn_ned_m=swapped)
    summary = json.loads(summary_path.read_text())
    agents = summary["distributed"]["agents"]
    assert len({a["pid"] for a in agents.values()}) == 4, agents  # one process per aircraft
    closest = summary["closest_pair"]
    assert closest["distance_m"] >= mission.safety.min_separation_m, closest  # whole flight
    periods = summary["transit_guard"]["periods"]
    assert periods.get("f1_1", 0) > 0 and periods.get("f1_2", 0) > 0, summary["transit_guard"]
    assert set(summary["phases"].values()) == {"done"}, summary["phases"]
    events = [json.loads(m.data) for m in read_messages(record) if m.topic == "/events"]
    assert any(e["kind"] == "mission_start" for e in events)  # both reached their start points
    landing_t = next(e["t_s"] for e in events if e["kind"] == "land")
    spells = [(e["vehicle"], e["t_s"] > landing_t) for e in events if e["kind"] == "transit_guard"]
    assert {("f1_1", False), ("f1_2", False), ("l1", True)} <= set(spells), spells
