"""Issue 11's goals in real time: the triangle flown with `--connect` against a mock fleet in a
process of its own (the paper's model, impaired both ways), as a user flies an external fleet.

    .venv/bin/python -m bench.links_realtime [--json F]

With the latency compensation on. Cells: the clean link, 20 % loss + 50 ms + 10 ms jitter,
5 % + 20 ms + 5 ms, 10 ms jitter alone; each 25 s of mission on the wall clock (about 80 s
with take-off and landing).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import multiprocessing
import time
from pathlib import Path
from typing import Any

from bench.common import machine
from firmware_sim.impairment_config import ImpairmentConfig, LinkImpairment
from gcs.autopilot.mock import mission_fleet
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.plan import flight_plan
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

CELLS = ((0.0, 0.0, 0.0), (0.2, 50.0, 10.0), (0.05, 20.0, 5.0), (0.0, 0.0, 10.0))
DURATION_S = 25.0


def _run_fleet(api: int, local: int, impairment: tuple[float, float, float], stop: Any) -> None:
    async def serve() -> None:
        mission = load_mission("triangle")
        link = LinkImpairment(ImpairmentConfig(*impairment), "both") if any(impairment) else None
        fleet = mission_fleet(mission, flight_plan(mission), False, api, local, False, 0, ideal=True,
                              link_impairment=link)  # fmt: skip
        async with fleet:
            while not stop.is_set():
                await asyncio.sleep(0.1)

    asyncio.run(serve())


def fly_cell(impairment: tuple[float, float, float]) -> dict[str, Any]:
    mission = load_mission("triangle")
    api, local = free_port_run(11), free_port_run(11)
    stop = multiprocessing.Event()
    proc = multiprocessing.Process(target=_run_fleet, args=(api, local, impairment, stop), daemon=True)
    proc.start()
    try:
        urls = tuple(f"udpin://127.0.0.1:{api + i}" for i in range(11))
        opts = FlyOptions(
            mission, duration_s=DURATION_S, connect=urls, lockstep=False, latency_compensation=True
        )
        result = asyncio.run(fly(opts))
    finally:
        stop.set()
        proc.join(10)
        if proc.is_alive():
            proc.kill()
    s = flight_summary(mission, result, None, "connect")
    counts = {k: sum(m[k] for m in s["messages"].values()) for k in ("lost", "reordered", "duplicated")}
    return {
        "loss": impairment[0], "latency_ms": impairment[1], "jitter_ms": impairment[2],
        "settle_time_s": s.get("settle_time_s", {}),
        "steady_formation_error_m": s.get("steady_formation_error_m"),
        "follower_velocity_error_m_s": s.get("follower_velocity_error_m_s"),
        "min_separation_m": s.get("min_separation_m"), "phases": s["phases"], "frames": counts,
        "objectives_failed": failed_objectives(mission, s), "real_time_factor": s.get("real_time_factor"),
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    rows = []
    for cell in CELLS:
        started = time.perf_counter()
        rows.append(fly_cell(cell))
        r = rows[-1]
        print(f"{cell}: settle 5 cm {r['settle_time_s'].get('0.05')}, "
              f"steady {r['steady_formation_error_m']}, "
              f"min sep {r['min_separation_m']}, frames {r['frames']}, failed {r['objectives_failed'][:1]} "
              f"({time.perf_counter() - started:.0f} s)")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "cells": rows}, indent=1))


if __name__ == "__main__":
    main()
