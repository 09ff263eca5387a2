"""`gcs fly --distributed --autopilot px4-sih`: the referee for one agent process per aircraft.
Four real PX4 SIH instances (l0 and three leaders), each flown by its own `gcs agent` process
through the router, guard on, in real time: every aircraft landed, the mission's px4-sih
objectives held, every PX4 process gone afterwards, and the merged record replays exactly."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from test_px4_sih_flight import _processes_under

from gcs.flight.free_ports import free_port_run, free_tcp_port

GCS = [sys.executable, "-m", "gcs.cli"]
# Four agents and four PX4 in real time: beside two lockstep workers on this 2-core machine it
# ran at ~40 Hz and missed its objectives in four of seven suite runs (2026-12-17); the README's
# runner (tools/run_tests.py) flies it with the machine to itself.
pytestmark = pytest.mark.timeout(300)


def test_four_px4_sih_instances_each_flown_by_its_own_agent(px4_sih_dir, tmp_path):
    mission = tmp_path / "leaders.toml"
    subprocess.run([*GCS, "generate-mission", "--clusters", "3", "--followers", "0", "--out", str(mission)],
                   check=True, capture_output=True)  # fmt: skip
    record, summary_json = tmp_path / "f.mcap", tmp_path / "summary.json"
    env = {**os.environ, "PX4_SIH_DIR": str(px4_sih_dir)}
    fly = subprocess.run(
        [*GCS, "fly", "--distributed", "--mission", str(mission), "--autopilot", "px4-sih",
         "--separation-guard", "--duration", "20",
         "--base-port", str(free_port_run(4)), "--fleet-base-port", str(free_port_run(4)), "--no-qgc-link",
         "--zenoh-listen", f"tcp/127.0.0.1:{free_tcp_port()}",
         "--record", str(record), "--summary-json", str(summary_json)],
        capture_output=True, text=True, env=env, timeout=260,
    )  # fmt: skip
    out = fly.stdout + fly.stderr
    assert fly.returncode == 0, out[-3000:]
    summary = json.loads(summary_json.read_text())
    assert summary["autopilot"] == "px4-sih" and set(summary["phases"].values()) == {"done"}
    agents = summary["distributed"]["agents"]
    assert len({a["pid"] for a in agents.values()}) == 4 and all(a["exit_code"] == 0 for a in agents.values())
    assert _processes_under(tmp_path / "f-px4-sih") == []
    replay = subprocess.run([*GCS, "replay", str(record), "--check"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout[-2000:]
