"""The three-aircraft distributed flight the distributed tests read, through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from gcs.flight.free_ports import free_port_run, free_tcp_port
from gcs.mission.generate import generate_mission_toml


def fly_three_distributed(work: Path, *extra: str) -> dict[str, Any]:
    """`gcs fly --distributed` of l0, l1 and f1_1 for a 4 s mission (too short for the
    triangle's objectives: its exit status is not the test's) with `extra` options."""
    mission_path = work / "three.toml"
    mission_path.write_text(generate_mission_toml(1, 1))
    record, summary = work / "flight.mcap", work / "summary.json"
    router = f"tcp/127.0.0.1:{free_tcp_port()}"
    api, fleet = free_port_run(3), free_port_run(3)
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--distributed", "--mission", str(mission_path), *extra,
        "--duration", "4", "--record", str(record), "--summary-json", str(summary),
        "--base-port", str(api), "--fleet-base-port", str(fleet), "--no-qgc-link", "--zenoh-listen", router,
    ]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=200)
    out = done.stdout + done.stderr
    assert summary.exists(), out
    return {"rc": done.returncode, "out": out, "record": record,
            "summary": json.loads(summary.read_text()), "agents": work / "flight-agents"}  # fmt: skip
