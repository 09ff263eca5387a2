"""`gcs fly --distributed` on the wall clock: the router restarted in flight."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rich.console import Console

from gcs.flight.distributed_session import run_distributed
from gcs.flight.free_ports import free_port_run, free_tcp_port
from gcs.flight.session import FlySettings
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages
from gcs.replay.engine import replay

pytestmark = [pytest.mark.timeout(240), pytest.mark.wall_clock]


def _three_with_the_router_down(tmp_path: Path, duration_s: float, outage: tuple[float, float]):  # type: ignore[no-untyped-def]
    """l0, l1 and f1_1 flown distributed on the wall clock, the router down (mission time, s)
    for `outage`: the mission, the merged record and the summary."""
    mission_path = tmp_path / "three.toml"
    mission_path.write_text(generate_mission_toml(1, 1))
    mission = load_mission(str(mission_path))
    record, summary = tmp_path / "outage.mcap", tmp_path / "outage.json"
    settings = FlySettings(
        lockstep=False, duration_s=duration_s, record=record, summary_json=summary,
        api_base_port=free_port_run(3), fleet_base_port=free_port_run(3), qgc_link=False,
    )  # fmt: skip
    router = f"tcp/127.0.0.1:{free_tcp_port()}"
    run_distributed(Console(), mission, str(mission_path), settings, router, router_outage=outage)
    return mission, record, json.loads(summary.read_text())


def test_a_router_restarted_within_the_silent_bound_loses_nobody(tmp_path: Path):
    """The router down 1.5 s in the mission (on the wall clock, as a real field's would be):
    agents fly on their last states, the clients meet the restarted router again and nobody
    lands early; the merged record still replays exactly."""
    _, record, s = _three_with_the_router_down(tmp_path, duration_s=5.0, outage=(1.5, 1.5))
    assert any("router down" in e for e in s["distributed"]["events"])
    assert any("router up again" in e for e in s["distributed"]["events"])
    assert s["phases"] == {"l0": "done", "l1": "done", "f1_1": "done"}
    details = [json.loads(m.data)["detail"] for m in read_messages(record) if m.topic == "/events"]
    assert not [d for d in details if "silent on the bus" in d]  # nobody taken for lost
    # Not asserted: the separation. Through an outage the guard keeps clear of where the others
    # were last heard, carried at their velocity; in the l0/l1 crossing that is not enough
    # (measured 0.275 and 0.545 m, docs/deployment.md).
    assert replay(record).largest == 0.0


def test_a_router_down_past_the_silent_bound_lands_whoever_steers_by_a_silent_peer(tmp_path: Path):
    """The router down 5 s from mission time 1.5 s of an 8 s mission, longer than [link]
    lost_after_s (3 s): l1 (which tracks l0) and f1_1 (which follows l1) hear nobody, fly on their
    last states for that bound, then land; l0, which needs no one, flies its mission to the end.
    Everyone lands, the supervisor gets its verdict once the router is back, the record replays."""
    mission, record, s = _three_with_the_router_down(tmp_path, duration_s=8.0, outage=(1.5, 5.0))
    assert s["phases"] == {"l0": "done", "l1": "done", "f1_1": "done"}
    events = [json.loads(m.data) for m in read_messages(record) if m.topic == "/events"]
    start = next(e["t_s"] for e in events if e["kind"] == "mission_start")
    silent = {e["vehicle"]: e["t_s"] - start for e in events if "silent on the bus" in e["detail"]}
    assert set(silent) == {"l1", "f1_1"}, events
    bound = mission.link.lost_after_s
    assert all(1.5 + bound - 0.5 <= tau <= 1.5 + bound + 1.0 for tau in silent.values()), silent
    lands = [e for e in events if e["kind"] == "land" and e["vehicle"] in (None, "l0")]
    assert any(e["t_s"] - start >= 8.0 - 0.1 for e in lands), events  # l0 flew to the end
    # Not asserted, as above: the separation (l1 landing where it was while l0 flew on came
    # 0.287 m from it in the first run, 2026-12-17).
    assert replay(record).largest == 0.0
