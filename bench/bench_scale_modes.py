"""Benchmark 2, the modes side by side: one ground-station process, one agent per aircraft, and
two agent processes that fly half the aircraft each.

For each size, in one run on the same machine:
- one process: benchmark 2's own flight (`bench.bench_scale.fly_size`: the fleet as a
  `firmware-sim` process, the ground station as `bench.scale_gcs`), recording on;
- distributed: `gcs fly --distributed --clock realtime --timing` (a zenoh router, the mock fleet
  in the supervisor's process, one `gcs agent` process per aircraft, each recording its own
  MCAP, as that mode always does);
- two group agents: the same with `--aircraft-per-agent ⌈N/2⌉`.
Same generated mission, same mission length. The distributed figures are the agents' own
(`gcs.flight.fleet_summary.fleet_timing`): the lowest agent's rate, every agent's missed
deadlines, the worst agent's p99 latency. CPU per period: the ground-station process's in one
process (every aircraft; not the fleet's, a process of its own), the median agent's when
distributed (its zenoh threads included), per aircraft it flies. Two cores carry at most about
2 × 20 ms of CPU per 20 ms period, whatever the mode: that is what limits the distributed mode
here, not the network.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.bench_scale import SIZES, fly_size
from bench.common import REPO, Figure, generated_mission
from gcs.flight.free_ports import free_port_run, free_tcp_port

MODE_SIZES = (4, 10, 29)  # aircraft; 4 = one cluster of two followers
QUICK_MODE_SIZES = (4, 10)
_SHAPES = {4: (1, 2), **SIZES}
BENCH = "2 real-time scale, by mode"


def fly_distributed(n_aircraft: int, mission_s: float, folder: Path, per_agent: int = 1) -> dict[str, Any]:
    clusters, followers = _SHAPES[n_aircraft]
    mission_path = generated_mission(clusters, followers, folder)
    name = f"distributed-{n_aircraft}-by-{per_agent}"
    summary = folder / f"{name}.json"
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--mission", str(mission_path), "--distributed",
           "--aircraft-per-agent", str(per_agent),
           "--clock", "realtime", "--duration", str(mission_s), "--timing", "--summary-json", str(summary),
           "--record", str(folder / f"{name}.mcap"), "--no-qgc-link",
           "--base-port", str(free_port_run(n_aircraft)), "--fleet-base-port", str(free_port_run(n_aircraft)),
           "--zenoh-listen", f"tcp/127.0.0.1:{free_tcp_port()}"]  # fmt: skip
    # Take-off, the climb and the landing take about 35 s; starting the agents and merging their
    # recordings about 1 s per aircraft more on two cores.
    limit_s = mission_s + 120.0 + n_aircraft * 3.0
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    with (folder / f"{name}.log").open("wb") as out:
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)
        try:
            proc.wait(limit_s)
        except subprocess.TimeoutExpired:
            proc.terminate()  # the supervisor stops its agents and fleet by PID
            proc.wait(60)
            late = f"{n_aircraft} aircraft distributed: still running after {limit_s:.0f} s"
            raise RuntimeError(late) from None
    if not summary.exists():
        raise RuntimeError(f"{n_aircraft} aircraft distributed: exit {proc.returncode}, no summary")
    return json.loads(summary.read_text())


def run(quick: bool = False) -> list[Figure]:
    mission_s = 5.0 if quick else 15.0
    figures: list[Figure] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in QUICK_MODE_SIZES if quick else MODE_SIZES:
            folder = Path(tmp) / str(n)
            folder.mkdir()
            half = -(-n // 2)
            modes = (
                ("one process", functools.partial(_one_process, n, mission_s, folder), n),
                ("distributed", functools.partial(fly_distributed, n, mission_s, folder), 1),
                ("2 group agents", functools.partial(fly_distributed, n, mission_s, folder, half), n / 2),
            )
            for mode, fly, per_agent in modes:
                figures += _mode_figures(n, mode, fly, per_agent)
    return figures


def _one_process(n: int, mission_s: float, folder: Path) -> dict[str, Any]:
    return fly_size(n, mission_s, folder, record=True, shape=_SHAPES[n])


def _mode_figures(n: int, mode: str, fly: Any, per_aircraft: float) -> list[Figure]:
    """`per_aircraft`: aircraft per process, what its CPU per period is divided by (the median
    agent's: for two groups of ⌈N/2⌉ and ⌊N/2⌋, N/2)."""
    label = f"{n} aircraft, {mode}"
    load = os.getloadavg()[0]
    started = time.monotonic()
    try:
        report = fly()
    except RuntimeError as exc:
        return [Figure(BENCH, label, None, "", "", None, load, {"error": str(exc)})]
    t = report.get("timing") or {}
    if not t.get("periods"):
        phases = sorted(set(report.get("phases", {}).values()))
        return [Figure(BENCH, label, None, "", "", None, load, {"error": f"no mission flown ({phases})"})]
    detail = {k: v for k, v in t.items() if k != "agents"} | {
        "phases_done": sum(p == "done" for p in report["phases"].values()), "aircraft": n,
        "bench_wall_s": round(time.monotonic() - started, 1),
    }  # fmt: skip
    cpu = t.get("cpu_ms_per_period")
    return [
        Figure(BENCH, f"{label}: control rate", t["rate_hz"], "Hz", "50", None, load, detail),
        Figure(BENCH, f"{label}: missed deadlines", t["missed_deadlines"], f"of {t['periods']}", "", None,
               load),
        Figure(BENCH, f"{label}: telemetry → setpoint p99", t["latency_p99_ms"], "ms", "", None, load),
        Figure(BENCH, f"{label}: CPU per period per aircraft", None if cpu is None else cpu / per_aircraft,
               "ms", "", None, load),
    ]  # fmt: skip
