"""`gcs fly --distributed --aircraft-per-agent 2`: agents that fly a group of aircraft each.

A three-aircraft mission (l0, l1, f1_1) in two agent processes, l0 and l1 in one, f1_1 alone:
every aircraft lands, the supervisor still sees an agent per aircraft (every order acknowledged
by each), the group's recording holds both its aircraft, and the merged recording replays
exactly, the group's tick as one batch of two and f1_1's alone. In lockstep the group flies
the flight an agent per aircraft flies, to the bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.flight.agent_files import part_file
from gcs.record.reader import read_messages
from gcs.replay.engine import replay
from gcs.replay.ticks import read_ticks

# the worker of test_distributed, whose flight (tests/gcs/flight/conftest.py) these compare with
pytestmark = [pytest.mark.timeout(240), pytest.mark.xdist_group("distributed")]


def test_two_processes_fly_three_aircraft_and_each_aircraft_answers_for_itself(grouped_flight):
    s = grouped_flight["summary"]
    assert s["phases"] == {"l0": "done", "l1": "done", "f1_1": "done"}, grouped_flight["out"]
    agents = s["distributed"]["agents"]
    assert agents["l0"]["pid"] == agents["l1"]["pid"] != agents["f1_1"]["pid"]
    orders = {o["order"]: o["acknowledged"] for o in s["distributed"]["orders"]}
    assert orders["arm"] == orders["go"] == ["f1_1", "l0", "l1"]
    assert set(s["messages"]) == {"l0", "l1", "f1_1"}
    assert all(m["received"] > 0 for m in s["messages"].values())


def test_the_group_records_both_its_aircraft_in_one_part(grouped_flight):
    folder = Path(grouped_flight["agents"])
    assert sorted(p.name for p in folder.glob("*.mcap")) == ["f1_1.mcap", "l0+l1.mcap"]
    assert part_file(folder, "l1", ".mcap") == folder / "l0+l1.mcap"
    assert part_file(folder, "f1_1", ".json") == folder / "f1_1.json"
    topics = {m.topic for m in read_messages(folder / "l0+l1.mcap")}
    assert {"/agent/l0/setpoint", "/agent/l1/setpoint"} <= topics and "/agent/f1_1/setpoint" not in topics


def test_the_merged_recording_replays_exactly_a_batch_per_process(grouped_flight):
    record = Path(grouped_flight["record"])
    ticks = list(read_ticks(record))
    assert len(ticks) > 150
    order = ["l0", "l1", "f1_1"]
    assert all(t.batches == (2, 1) and [a.name for a in t.agents] == order for t in ticks[5:-5])
    result = replay(record)
    assert sorted(result.vehicles) == ["f1_1", "l0", "l1"]
    assert all(d.ticks == len(ticks) for d in result.vehicles.values())
    assert result.largest == 0.0


def _setpoints(record: Path) -> dict[str, list[tuple[float, tuple[float, ...], float]]]:
    out: dict[str, list[tuple[float, tuple[float, ...], float]]] = {}
    for m in read_messages(record):
        if m.topic.startswith("/agent/") and m.topic.endswith("/setpoint"):
            sp = json.loads(m.data)
            out.setdefault(m.topic.split("/")[2], []).append((sp["t_s"], tuple(sp["q_wxyz"]), sp["thrust"]))
    return out


def test_in_lockstep_the_group_flies_the_flight_of_an_agent_per_aircraft_to_the_bit(
    grouped_flight, distributed_flight
):
    grouped = _setpoints(Path(grouped_flight["record"]))
    alone = _setpoints(Path(distributed_flight["record"]))
    assert sorted(grouped) == sorted(alone) == ["f1_1", "l0", "l1"]
    for name in alone:
        assert len(grouped[name]) == len(alone[name]) > 150, name
        assert grouped[name] == alone[name], name  # every tick's attitude and thrust, exactly
