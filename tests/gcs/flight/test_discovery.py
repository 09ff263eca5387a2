"""Aircraft never heard from: said while waiting, given up on after the discovery timeout,
reported "unseen" (never "done"), and the mission's objectives fail for them."""

import asyncio
import json
import logging
import os
import subprocess
import sys
from types import SimpleNamespace

import pytest

from gcs.autopilot.mock import mission_fleet
from gcs.flight.discovery import DiscoveryWatch
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives
from gcs.flight.plan import flight_plan
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.vehicle.commands import VehicleUnseen
from gcs.vehicle.config import Phase

MISSION = load_mission("triangle")
NAMES = MISSION.agent_names


def stub(phase: Phase = Phase.DISCOVER, heard: bool = False, waited_s: float = 0.0) -> SimpleNamespace:
    """What the watch reads of a Vehicle: its phase, its first heartbeat, its error."""
    error = VehicleUnseen("x", waited_s) if phase is Phase.UNSEEN else None
    telemetry = SimpleNamespace(last_heartbeat_s=1.0 if heard else None)
    return SimpleNamespace(phase=phase, telemetry=telemetry, error=error)


def messages(caplog) -> list[str]:  # type: ignore[no-untyped-def]
    return [r.getMessage() for r in caplog.records if r.name == "gcs.flight.discovery"]


def test_the_watch_names_the_silent_aircraft_and_links_every_few_seconds(caplog):
    caplog.set_level(logging.INFO, logger="gcs.flight.discovery")
    watch = DiscoveryWatch({"a": "udpin://0.0.0.0:1", "b": "udpin://0.0.0.0:2"}, 30.0)
    vehicles = {"a": stub(heard=True), "b": stub()}
    for t in range(0, 1200):  # 12 s at 100 Hz, from an arbitrary clock origin
        watch.check(100.0 + t / 100, vehicles)
    assert messages(caplog) == [
        f"waiting for the first heartbeat of 1 of 2 aircraft ({s} s, giving up at 30 s): b (udpin://0.0.0.0:2)"
        for s in (1, 6, 11)
    ]


def test_the_watch_says_once_in_one_line_whom_it_never_heard(caplog):
    watch = DiscoveryWatch({"a": "udpin://0.0.0.0:1", "b": "udpin://0.0.0.0:2", "c": "udp://h:3"}, 2.0)
    vehicles = {"a": stub(Phase.UNSEEN, waited_s=2.01), "b": stub(Phase.CONFIGURE, heard=True)}
    vehicles["c"] = stub(Phase.UNSEEN, waited_s=2.02)
    watch.check(0.0, vehicles)
    watch.check(0.02, vehicles)
    assert messages(caplog) == [
        "never heard from a (udpin://0.0.0.0:1), c (udp://h:3) in 2.0 s:"
        " is each one running, and is that its URL?"
    ]


def test_the_watch_is_quiet_when_everyone_answers(caplog):
    caplog.set_level(logging.INFO, logger="gcs.flight.discovery")
    watch = DiscoveryWatch({"a": "udpin://0.0.0.0:1"}, 30.0)
    watch.check(0.0, {"a": stub()})
    watch.check(0.5, {"a": stub(heard=True)})
    watch.check(10.0, {"a": stub(Phase.DONE, heard=True)})
    assert messages(caplog) == [] and watch.finished


def test_objectives_fail_for_aircraft_never_heard_from():
    summary = {
        "phases": dict.fromkeys(NAMES, "done") | {"f6": "unseen", "f7": "unseen"},
        "errors": {n: "vehicle n: never heard: no heartbeat in 2.0 s" for n in ("f6", "f7")},
        "settle_time_s": {},
        "autopilot": "connect",
    }
    lines = failed_objectives(MISSION, summary)
    assert lines[0] == "never heard from (no heartbeat, nothing flown): f6, f7"
    assert not any("not landed" in line or line.startswith("f6:") for line in lines)


def test_a_lockstep_fleet_missing_one_aircraft_flies_none_and_reports_it_unseen():
    api, local = free_port_run(11), free_port_run(11)
    silent = free_port_run(1)
    plan = flight_plan(MISSION)

    async def scenario():
        fleet = mission_fleet(MISSION, plan[:10], True, api, local, False, seed=1)  # no f7
        async with fleet:
            urls = tuple(f"udpin://127.0.0.1:{api + i}" for i in range(10)) + (f"udpin://127.0.0.1:{silent}",)
            return await fly(FlyOptions(MISSION, duration_s=6.0, connect=urls, discovery_timeout_s=1.0))

    result = asyncio.run(scenario())
    assert result.phases["f7"] == "unseen" and "never heard" in result.errors["f7"]
    assert {result.phases[n] for n in NAMES[:10]} == {"done"}  # heard, landed before the mission
    assert result.mission_start_s is None


def test_lockstep_with_nobody_reporting_a_period_gives_up_after_the_timeout():
    base = free_port_run(11)
    urls = tuple(f"udpin://127.0.0.1:{base + i}" for i in range(11))
    opts = FlyOptions(MISSION, lockstep=True, connect=urls, discovery_timeout_s=1.0)
    result = asyncio.run(asyncio.wait_for(fly(opts), 20))
    assert set(result.phases.values()) == {"unseen"} and result.trace is None


@pytest.mark.timeout(60)
def test_gcs_fly_connect_to_silent_urls_gives_up_naming_them(tmp_path):
    base = free_port_run(11)
    urls = [f"udpin://127.0.0.1:{base + i}" for i in range(11)]
    summary = tmp_path / "summary.json"
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--mission", "triangle", "--discovery-timeout", "2"]
    cmd += [arg for url in urls for arg in ("--connect", url)]
    cmd += ["--record", str(tmp_path / "f.mcap"), "--summary-json", str(summary)]
    env = os.environ | {"COLUMNS": "1000"}  # the log's own wrapping aside, each record is one line
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=50, env=env)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    assert "Traceback" not in out
    waiting = [line for line in out.splitlines() if "waiting for the first heartbeat of 11 of 11" in line]
    assert waiting and all(url in waiting[0] for url in urls), out
    (never,) = [line for line in out.splitlines() if "never heard from l0" in line]
    named = ", ".join(f"{n} ({url})" for n, url in zip(NAMES, urls, strict=True))
    assert f"never heard from {named} in 2." in never
    assert "objective failed finite-time: never heard from (no heartbeat, nothing flown): l0, l1" in out
    phases = json.loads(summary.read_text())["phases"]
    assert phases == dict.fromkeys(NAMES, "unseen")
