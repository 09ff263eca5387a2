"""`gcs fly --distributed --aircraft-per-agent 2`: agents that fly a group of aircraft each.

A three-aircraft mission (l0, l1, f1_1) in two agent processes, l0 and l1 in one, f1_1 alone:
every aircraft lands, the supervisor still sees an agent per aircraft (every order acknowledged
by each), the group's recording holds both its aircraft, and the merged recording replays
exactly, the group's tick as one batch of two and f1_1's alone.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.flight.supervisor import part_file
from gcs.record.reader import read_messages
from gcs.replay.engine import replay
from gcs.replay.ticks import read_ticks
from tests.gcs.flight.distributed_kit import fly_three_distributed

pytestmark = [pytest.mark.timeout(240), pytest.mark.xdist_group("distributed_groups")]


@pytest.fixture(scope="module")
def grouped_flight(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    return fly_three_distributed(tmp_path_factory.mktemp("grouped"), "--aircraft-per-agent", "2")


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
