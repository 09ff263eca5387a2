"""Issue 11's map of tolerance: the triangle through impaired links, both directions.

    .venv/bin/python -m bench.bench_links [--quick] [--json bench/links.json]
                                          [--figures docs/figures] [--markdown docs/links.md]

Every cell is one lockstep flight of the triangle on the mock flown as the paper's model
(`ideal_mock`: the link is the only thing between the laws and the airframes), with the mock's
seeded impairment on what every vehicle sends and receives: loss {0, 5, 20 %} × latency
{0, 20, 50 ms} × jitter {0, 10 ms}, both laws, with the latency compensation on and off. Per
cell: settle times, steady error, follower velocity error, minimum separation, vehicles lost,
the link counters, and whether the mission's objectives held. The separation guard flies as
`gcs fly` flies it by default (mission [safety]). `--quick` flies the finite-time
law only, with the compensation on and off.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import itertools
import json
import logging
import time
from pathlib import Path
from typing import Any

from rich.progress import Progress

from bench.common import machine
from firmware_sim.impairment_config import ImpairmentConfig, LinkImpairment
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

LOSS = (0.0, 0.05, 0.2)
LATENCY_MS = (0.0, 20.0, 50.0)
JITTER_MS = (0.0, 10.0)
DURATION_S = 25.0
MISSION = "triangle"


@dataclasses.dataclass(frozen=True)
class Cell:
    law: str
    compensation: bool
    loss: float
    latency_ms: float
    jitter_ms: float

    @property
    def impairment(self) -> LinkImpairment | None:
        if not (self.loss or self.latency_ms or self.jitter_ms):
            return None
        return LinkImpairment(ImpairmentConfig(self.loss, self.latency_ms, self.jitter_ms), "both")


def fly_cell(cell: Cell, seed: int = 0) -> dict[str, Any]:
    mission = load_mission(MISSION)
    n = len(mission.agent_names)
    opts = FlyOptions(
        mission, law=cell.law, duration_s=DURATION_S, api_base_port=free_port_run(n),  # type: ignore[arg-type]
        fleet_base_port=free_port_run(n), gcs_link=False, ideal_mock=True, seed=seed,
        latency_compensation=cell.compensation, link_impairment=cell.impairment,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    summary = flight_summary(mission, result, None, "ideal-mock")
    failed = failed_objectives(mission, summary)
    counts = {k: sum(m[k] for m in summary["messages"].values()) for k in ("lost", "reordered", "duplicated")}
    return {
        **dataclasses.asdict(cell),
        "settle_time_s": summary.get("settle_time_s", {}),
        "steady_formation_error_m": summary.get("steady_formation_error_m"),
        "follower_velocity_error_m_s": summary.get("follower_velocity_error_m_s"),
        "min_separation_m": summary.get("min_separation_m"),
        "closest_pair_whole_flight_m": (summary.get("closest_pair") or {}).get("distance_m"),
        "guard_intervention_ticks": summary["separation_guard"].get("intervention_ticks"),
        "vehicles_lost": sorted(n for n, p in summary["phases"].items() if p == "lost"),
        "frames": counts,
        "objectives_failed": failed,
        "real_time_factor": summary.get("real_time_factor"),
    }


def cells(quick: bool) -> list[Cell]:
    laws = ("finite-time",) if quick else ("finite-time", "pd")
    out = []
    for law, comp, loss, lat, jit in itertools.product(laws, (True, False), LOSS, LATENCY_MS, JITTER_MS):
        out.append(Cell(law, comp, loss, lat, jit))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--figures", type=Path, default=None, help="write the heat maps here")
    ap.add_argument("--markdown", type=Path, default=None, help="rewrite the table in this page")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    todo = cells(args.quick)
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    with Progress() as progress:
        task = progress.add_task("impaired flights", total=len(todo))
        for cell in todo:
            rows.append(fly_cell(cell))
            progress.advance(task)
    report = {"machine": machine(), "wall_s": round(time.perf_counter() - started, 1), "cells": rows}
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    from bench.links_report import heat_maps, markdown_table, rewrite_page

    if args.figures:
        for path in heat_maps(rows, args.figures):
            print(f"figure written to {path}")
    if args.markdown:
        rewrite_page(args.markdown, markdown_table(report))
        print(f"table written to {args.markdown}")


if __name__ == "__main__":
    main()
