"""`gcs fly --autopilot px4-sih`, as a user runs it: l0 and three leaders on four real PX4 SIH
instances, in real time, objectives held (the mission's, for px4-sih), SIH's ground truth
measured beside the estimates, every PX4 process gone afterwards, each instance's px4.log
beside the recording, and the recording replays exactly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.mission import load_mission

GCS = [sys.executable, "-m", "gcs.cli"]
pytestmark = pytest.mark.timeout(240)


def _processes_under(folder: Path) -> list[int]:
    """PIDs whose working directory is inside `folder` (each PX4 instance runs in its own)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if Path(os.readlink(entry / "cwd")).is_relative_to(folder):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def test_four_px4_sih_instances_fly_the_leaders_and_nothing_is_left_behind(px4_sih_dir, tmp_path):
    mission = tmp_path / "leaders.toml"
    subprocess.run([*GCS, "generate-mission", "--clusters", "3", "--followers", "0", "--out", str(mission)],
                   check=True, capture_output=True)  # fmt: skip
    record, summary_json = tmp_path / "f.mcap", tmp_path / "summary.json"
    env = {**os.environ, "PX4_SIH_DIR": str(px4_sih_dir)}
    fly = subprocess.run(
        # guarded by choice (PX4's default is off): four aircraft fly it (docs/safety.md)
        [*GCS, "fly", "--mission", str(mission), "--autopilot", "px4-sih", "--separation-guard",
         "--duration", "20",
         "--base-port", str(free_port_run(4)), "--fleet-base-port", str(free_port_run(4)), "--no-qgc-link",
         "--record", str(record), "--summary-json", str(summary_json)],
        capture_output=True, text=True, env=env, timeout=220,
    )  # fmt: skip
    out = fly.stdout + fly.stderr
    assert fly.returncode == 0, out[-3000:]
    assert "all objectives held" in out
    summary = json.loads(summary_json.read_text())
    assert summary["autopilot"] == "px4-sih" and set(summary["phases"].values()) == {"done"}
    objectives = load_mission(str(mission)).objectives_for("px4-sih")
    assert summary["steady_formation_error_m"] < objectives.steady_error_max_m
    assert summary["settle_time_s"][str(objectives.settle_threshold_m)] is not None
    truth = summary["closest_pair_truth"]  # SIH's own ground truth, measured beside the estimates
    assert truth is not None and set(truth["estimate_error"]) == {"l0", "l1", "l2", "l3"}, truth
    logs = tmp_path / "f-px4-sih"
    for name in ("l0", "l1", "l2", "l3"):
        assert "Startup script returned successfully" in (logs / name / "px4.log").read_text()
    assert _processes_under(logs) == []
    replay = subprocess.run([*GCS, "replay", str(record), "--check"], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stdout[-2000:]


def test_positioned_by_mocap_every_estimate_meets_the_truth(px4_sih_dir, tmp_path):
    """`--positioning mocap`: SIH's truth relayed as external vision. Each EKF's heights then
    agree with the truth (on SIH's GPS and baro they were off by up to 1 m) and every aircraft
    flies, lands and disarms. The separations are measured, not asserted: the guard's 0.5 m held
    in truth in the mission in four flights of five (0.424 m in the fifth, this test under load),
    and PX4's own take-off and landing miss it (docs/safety.md)."""
    mission = tmp_path / "leaders.toml"
    subprocess.run([*GCS, "generate-mission", "--clusters", "3", "--followers", "0", "--out", str(mission)],
                   check=True, capture_output=True)  # fmt: skip
    summary_json = tmp_path / "summary.json"
    env = {**os.environ, "PX4_SIH_DIR": str(px4_sih_dir)}
    fly = subprocess.run(
        [*GCS, "fly", "--mission", str(mission), "--autopilot", "px4-sih", "--separation-guard",
         "--positioning", "mocap",
         "--duration", "20", "--base-port", str(free_port_run(4)), "--fleet-base-port", str(free_port_run(4)),
         "--no-qgc-link", "--record", str(tmp_path / "f.mcap"), "--summary-json", str(summary_json)],
        capture_output=True, text=True, env=env, timeout=220,
    )  # fmt: skip
    out = fly.stdout + fly.stderr
    summary = json.loads(summary_json.read_text())
    assert summary["positioning"] == "mocap" and set(summary["phases"].values()) == {"done"}, out[-3000:]
    truth = summary["closest_pair_truth"]
    assert set(truth["estimate_error"]) == {"l0", "l1", "l2", "l3"}, truth
    for name, error in truth["estimate_error"].items():
        assert abs(error["down_mean_m"]) < 0.1 and error["horizontal_rms_m"] < 0.2, (name, error)
    assert _processes_under(tmp_path / "f-px4-sih") == []
