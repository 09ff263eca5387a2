"""Run the benchmarks, print a table, write JSON.

    .venv/bin/python -m bench.run_all [--quick] [--only NAME ...] [--json bench/results.json]

Names: control, codec, fleet, mavsdk, loop (benchmarks 1 and 5), scale (benchmark 2),
scale-modes (benchmark 2 in one process, distributed, and by two group agents, side by side).
Every figure carries the 1-minute load average when it was taken; see docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import functools
import json
import logging
import time
from collections.abc import Callable
from pathlib import Path

from rich.console import Console
from rich.table import Table

from bench.common import Figure, cpu_ticks, machine, steal_share

log = logging.getLogger("bench")
Benchmark = Callable[[bool], list[Figure]]


def _registry(record: bool, uvloop: bool) -> dict[str, tuple[str, Benchmark]]:
    from bench import (
        bench_codec,
        bench_control,
        bench_fleet_figures,
        bench_loop,
        bench_mavsdk,
        bench_scale,
        bench_scale_modes,
    )

    return {
        "control": ("4: one control step, vectorised", bench_control.run),
        "codec": ("3: codec against plain pymavlink", bench_codec.run),
        "fleet": ("the mock fleet alone (bench/bench_fleet.py)", bench_fleet_figures.run),
        "mavsdk": ("6: offboard setpoint rate, MAVSDK against gcs", bench_mavsdk.run),
        "loop": ("1 and 5: triangle full loop in lockstep, recording on and off", bench_loop.run),
        "scale": (
            "2: real-time scale, ground station and fleet in separate processes",
            functools.partial(bench_scale.run, record=record, uvloop=uvloop),
        ),
        "scale-modes": (
            "2, the modes: one process, an agent process per aircraft, two group agents; recording on",
            bench_scale_modes.run,
        ),
    }


def _fmt(value: float | None) -> str:
    if value is None:
        return "—"
    if value == int(value) and abs(value) < 1e6:
        return str(int(value))
    return f"{value:.3g}" if abs(value) < 100 else f"{value:,.0f}"


def table(figures: list[Figure]) -> Table:
    t = Table(title="gcs benchmarks")
    for col, justify in (("benchmark", "left"), ("figure", "left"), ("value", "right"), ("unit", "left"),
                         ("target", "left"), ("met", "center"), ("load 1m", "right")):  # fmt: skip
        t.add_column(col, justify=justify)  # type: ignore[arg-type]
    for f in figures:
        met = {True: "[green]yes[/green]", False: "[red]no[/red]", None: ""}[f.met]
        error = str(f.detail.get("error", ""))[:60]
        value = _fmt(f.value) if f.value is not None else f"[red]failed[/red] {error}"
        t.add_row(f.benchmark, f.name, value, f.unit, f.target, met, f"{f.load_1m:.2f}")
    return t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes and shorter runs")
    parser.add_argument("--only", action="append", default=None, metavar="NAME", help="repeatable")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument("--record", action="store_true", help="scale: record every flight (default: one)")
    parser.add_argument("--uvloop", action="store_true", help="scale: ground station on uvloop")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    registry = _registry(record=args.record, uvloop=args.uvloop)
    names = args.only or list(registry)
    unknown = [n for n in names if n not in registry]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; choose from {list(registry)}")
    console = Console(width=None if Console().is_terminal else 150)
    info = machine()
    console.print(f"{info['cpu_model']} × {info['nproc']}, python {info['python']}, commit {info['commit']}, "
                  f"load {info['load_1m_5m_15m']}, yardstick {info['yardstick_s']} s")  # fmt: skip
    ticks_at_start = cpu_ticks()
    figures: list[Figure] = []
    seconds: dict[str, float] = {}
    for name in names:
        title, bench = registry[name]
        console.rule(f"{name}: {title}")
        start = time.monotonic()
        try:
            got = bench(args.quick)
        except Exception as exc:  # one benchmark's failure must not lose the others' figures
            log.exception("benchmark %s failed", name)
            got = [Figure(name, title, None, "", detail={"error": f"{type(exc).__name__}: {exc}"})]
        seconds[name] = round(time.monotonic() - start, 1)
        figures += got
        console.print(f"{name}: {len(got)} figures in {seconds[name]} s")
    steal = steal_share(ticks_at_start, cpu_ticks())
    console.rule("all")
    console.print(f"CPU stolen by the hypervisor during the run: {steal}")
    console.print(table(figures))
    if args.json is not None:
        payload = {"machine": info, "quick": args.quick, "seconds_per_benchmark": seconds,
                   "load_at_end": machine()["load_1m_5m_15m"], "steal_share": steal,
                   "figures": [f.as_dict() for f in figures]}  # fmt: skip
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2, default=str) + "\n", encoding="utf-8")
        console.print(f"figures written to {args.json}")


if __name__ == "__main__":
    main()
