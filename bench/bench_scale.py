"""Benchmark 2: real-time control of N aircraft, ground station and fleet in separate processes.

For each size a mission is generated (`gcs generate-mission`, M clusters of F followers), its
fleet written as a vehicle-config file (`gcs.autopilot.mock.vehicle_config_toml`) and
started as `firmware-sim run --clock realtime`; the ground station is `bench.scale_gcs`
(`gcs fly --clock realtime --connect ...` with the timing hook on; recording to MCAP for one
size, see `run`). Both are child processes of this one on free loopback ports, stopped by PID
within a time bound.
Figures come from the mission periods (see gcs/flight/timing.py for the definitions).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.common import REPO, Figure, generated_mission
from gcs.autopilot.mock import vehicle_config_toml
from gcs.flight.free_ports import free_port_run
from gcs.flight.plan import flight_plan
from gcs.mission import load_mission

SIZES = {10: (3, 2), 29: (4, 6), 100: (9, 10), 199: (9, 21)}  # aircraft: (clusters, followers)
QUICK_SIZES = (10, 100)
RECORDED_SIZE = 29  # the one size also flown with recording on, to show what it costs
UNGUARDED_SIZE = 100  # the one size also flown without the separation guard (gcs fly's default: on)
STOP_WAIT_S = 10.0


def _stop(proc: subprocess.Popen[bytes], name: str) -> None:
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(STOP_WAIT_S)
    except subprocess.TimeoutExpired:
        print(f"bench: {name} (pid {proc.pid}) ignored SIGTERM; killing it", file=sys.stderr)
        proc.kill()
        proc.wait(STOP_WAIT_S)


def fly_size(n_aircraft: int, mission_s: float, folder: Path, record: bool = True,
             uvloop: bool = False, shape: tuple[int, int] | None = None,
             guard: bool = True) -> dict[str, Any]:  # fmt: skip
    """`shape`: (clusters, followers per cluster), by default this benchmark's for the size."""
    clusters, followers = shape or SIZES[n_aircraft]
    mission_path = generated_mission(clusters, followers, folder)
    mission = load_mission(str(mission_path))
    plan = flight_plan(mission)
    assert len(plan) == n_aircraft
    fleet_file = folder / f"fleet-{n_aircraft}.toml"
    fleet_file.write_text(vehicle_config_toml(mission, plan), encoding="utf-8")
    api, local = free_port_run(n_aircraft), free_port_run(n_aircraft)
    out = folder / f"timing-{n_aircraft}.json"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    fleet_cmd = [sys.executable, "-m", "firmware_sim.cli", "--vehicle-config", str(fleet_file),
                 "--base-port", str(api), "--local-base-port", str(local), "--no-gcs",
                 "--clock", "realtime", "--log-level", "WARNING"]  # fmt: skip
    gcs_cmd = [sys.executable, "-m", "bench.scale_gcs", "--mission", str(mission_path),
               "--base-port", str(api), "--duration", str(mission_s), "--out", str(out)]  # fmt: skip
    if record:
        gcs_cmd += ["--record", str(folder / f"scale-{n_aircraft}.mcap")]
    if uvloop:
        gcs_cmd.append("--uvloop")
    if not guard:
        gcs_cmd.append("--no-separation-guard")
    # Take-off, the climb to the start points and the landing take about 35 s of real time.
    limit_s = mission_s + 90.0 + n_aircraft * 0.2
    fleet = subprocess.Popen(fleet_cmd, cwd=REPO, env=env)
    gcs = None
    try:
        gcs = subprocess.Popen(gcs_cmd, cwd=REPO, env=env)
        try:
            gcs.wait(limit_s)
        except subprocess.TimeoutExpired:
            raise RuntimeError(
                f"{n_aircraft} aircraft: ground station still running after {limit_s:.0f} s"
            ) from None
        if gcs.returncode != 0:
            raise RuntimeError(f"{n_aircraft} aircraft: ground station exited with {gcs.returncode}")
        fleet_alive = fleet.poll() is None
    finally:
        if gcs is not None:
            _stop(gcs, "ground station")
        _stop(fleet, "fleet")
    report = json.loads(out.read_text())
    report["fleet_alive_at_end"] = fleet_alive
    return report


def run(quick: bool = False, record: bool = False, uvloop: bool = False) -> list[Figure]:
    """Every size without recording (the control path's own capacity), then one size with it.

    `record=True` records every flight instead.
    """
    mission_s = 5.0 if quick else 15.0
    sizes = QUICK_SIZES if quick else tuple(SIZES)
    flights = [(n, record, True) for n in sizes] + ([] if record else [(RECORDED_SIZE, True, True)])
    flights.append((UNGUARDED_SIZE, record, False))
    figures: list[Figure] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, recording, guard in flights:
            figures += _figures(n, recording, mission_s, Path(tmp), uvloop, guard)
    return figures


def _figures(
    n: int, recording: bool, mission_s: float, folder: Path, uvloop: bool, guard: bool = True
) -> list[Figure]:
    label = f"{n} aircraft" + (", recording" if recording else "") + ("" if guard else ", guard off")
    targets = n >= 100 and not recording
    load = os.getloadavg()[0]
    started = time.monotonic()
    try:
        report = fly_size(n, mission_s, folder, recording, uvloop, guard=guard)
    except RuntimeError as exc:
        return [Figure("2 real-time scale", label, None, "", "", False, load, {"error": str(exc)})]
    t = report["timing"]
    if t["periods"] == 0:
        phases = sorted(set(report["phases"].values()))
        error = {"error": f"no mission flown (final phases {phases})", **report}
        return [Figure("2 real-time scale", label, None, "", "", False, load, error)]
    detail = {**t, "all_done": set(report["phases"].values()) == {"done"}, "recording": recording,
              "guard": guard, "messages_lost": report["messages_lost"], "mission_s": mission_s,
              "bench_wall_s": round(time.monotonic() - started, 1)}  # fmt: skip
    p99, med, worst = t["latency_p99_ms"], t["latency_median_ms"], t["latency_max_ms"]
    if p99 is None:  # no SET_ATTITUDE_TARGET in the mission: every aircraft braked (stale telemetry)
        latency = Figure(
            "2 real-time scale",
            f"{label}: telemetry → setpoint p99",
            None,
            "ms",
            "< 5" if targets else "",
            False if targets else None,
            load,
            {"error": "no attitude setpoint sent in the mission (every aircraft braked?)"},
        )
    else:
        latency = Figure(
            "2 real-time scale",
            f"{label}: telemetry → setpoint p99 (median {med:.1f}, max {worst:.1f})",
            p99,
            "ms",
            "< 5" if targets else "",
            p99 < 5 if targets else None,
            load,
        )
    return [
        Figure("2 real-time scale", f"{label}: control rate", t["rate_hz"], "Hz", "50", None, load, detail),
        Figure("2 real-time scale", f"{label}: missed deadlines", t["missed_deadlines"],
               f"of {t['periods']}", "0" if targets else "", t["missed_deadlines"] == 0 if targets else None,
               load),
        latency,
    ]  # fmt: skip
