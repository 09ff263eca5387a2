"""Benchmarks 1 and 5: the triangle's full loop in lockstep, as fast as it goes; recording's cost.

One flight is what `gcs fly --mission triangle` does: 11 vehicles of the mock fleet, 50 Hz
control, MAVLink over UDP on loopback, the zenoh bus between agents, take-off to landing.
The real-time factor is the flight's simulated time over its wall time (from the first period
to the last; start-up and the recorder's final flush are outside both). Recording on writes the
MCAP `gcs fly` writes; off passes no recorder. Flights with recording on and off alternate, so
a change of machine load hits both alike; the best of each is reported.
"""

from __future__ import annotations

import asyncio
import os
import tempfile
import time
from pathlib import Path

from bench.common import Figure, at_least
from gcs.flight.free_ports import free_port_run
from gcs.flight.runner import FlightResult, FlyOptions, fly
from gcs.mission import load_mission
from gcs.record.recorder import FlightRecorder

MISSION = "triangle"


def flight(record: bool, duration_s: float, folder: Path) -> FlightResult:
    mission = load_mission(MISSION)
    n = 1 + len(mission.leaders) + len(mission.followers)
    recorder = None
    if record:
        metadata = {"mission": MISSION, "law": "finite-time", "clock": "lockstep"}
        recorder = FlightRecorder(folder / f"bench-{time.monotonic_ns()}.mcap", metadata, {})
    opts = FlyOptions(
        mission, duration_s=duration_s, api_base_port=free_port_run(n), fleet_base_port=free_port_run(n),
        gcs_link=False, recorder=recorder,
    )  # fmt: skip
    try:
        result = asyncio.run(fly(opts))
    finally:
        if recorder is not None:
            recorder.close()
    if set(result.phases.values()) != {"done"}:
        raise RuntimeError(f"benchmark flight did not finish cleanly: {result.phases}")
    return result


def rtf(result: FlightResult) -> float:
    return result.sim_time_s / result.wall_time_s


def run(quick: bool = False) -> list[Figure]:
    duration = 10.0 if quick else 20.0
    rounds = 1 if quick else 2
    on: list[float] = []
    off: list[float] = []
    sim_s, load_on = 0.0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            r_on = flight(True, duration, Path(tmp))
            on.append(rtf(r_on))
            load_on = os.getloadavg()[0]
            r_off = flight(False, duration, Path(tmp))
            off.append(rtf(r_off))
            sim_s = r_on.sim_time_s
    best_on, best_off = max(on), max(off)
    detail = {"mission_s": duration, "flight_sim_s": round(sim_s, 2), "runs_on": [round(x, 2) for x in on],
              "runs_off": [round(x, 2) for x in off]}  # fmt: skip
    ratio = best_on / best_off
    return [
        Figure("1 full loop", "triangle lockstep, recording on: real-time factor", best_on, "×", "≥ 20",
               at_least(best_on, 20.0), load_on, detail),
        Figure("1 full loop", "triangle lockstep, recording off: real-time factor", best_off, "×",
               detail=detail),
        Figure("5 recording", "real-time factor on / off", ratio, "×", "≥ 0.95", at_least(ratio, 0.95),
               detail=detail),
    ]  # fmt: skip
