"""The separation guard's cost and effect: the triangle with and without it (docs/safety.md).

    .venv/bin/python -m bench.bench_separation [--json bench/separation.json]

Four lockstep flights of the whole mission (40 s): the mock as the paper's model (`ideal_mock`,
held to 5 cm) and as PX4 measures (the default, held to 0.25 m), each with the guard on (the
default) and off (`--no-separation-guard`). Per flight: settle times, steady error, the
mission's minimum separation, the closest pair over the whole flight (take-off and landing
included), the guard's interventions, and the objectives' verdict.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import time
from pathlib import Path
from typing import Any

from bench.common import machine
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission


def fly_one(ideal: bool, guard: bool) -> dict[str, Any]:
    mission = load_mission("triangle")
    n = len(mission.agent_names)
    opts = FlyOptions(
        mission, api_base_port=free_port_run(n), fleet_base_port=free_port_run(n), gcs_link=False,
        ideal_mock=ideal, separation_guard=guard,
    )  # fmt: skip
    autopilot = "ideal-mock" if ideal else "mock"
    s = flight_summary(mission, asyncio.run(fly(opts)), None, autopilot)
    return {
        "autopilot": autopilot,
        "guard": guard,
        "settle_time_s": s["settle_time_s"],
        "steady_formation_error_m": s["steady_formation_error_m"],
        "follower_velocity_error_m_s": s["follower_velocity_error_m_s"],
        "min_separation_m": s["min_separation_m"],
        "closest_pair": s["closest_pair"],
        "separation_guard": s["separation_guard"],
        "objectives_failed": failed_objectives(mission, s),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    started = time.perf_counter()
    rows = [fly_one(ideal, guard) for ideal in (True, False) for guard in (False, True)]
    report = {"machine": machine(), "wall_s": round(time.perf_counter() - started, 1), "flights": rows}
    text = json.dumps(report, indent=1)
    if args.json:
        args.json.write_text(text)
    for r in rows:
        closest = r["closest_pair"]
        print(
            f"{r['autopilot']:10} guard {'on ' if r['guard'] else 'off'} settle {r['settle_time_s']} "
            f"steady {r['steady_formation_error_m']:.4f} m, mission min sep {r['min_separation_m']:.3f} m, "
            f"closest {closest['distance_m']:.3f} m {closest['pair']} ({closest['phases'][0]}), "
            f"guard ticks {r['separation_guard'].get('intervention_ticks', '-')}, "
            f"failed {r['objectives_failed'] or 'none'}"
        )


if __name__ == "__main__":
    main()
