"""The ground-station process of benchmark 2: `gcs fly --clock realtime --connect ...` with timing.

    python -m bench.scale_gcs --mission FILE --base-port P --duration S --out timing.json

Flies the mission in real time against a fleet already running elsewhere (vehicle i sends its
API link to P + i), with the wall-clock timing hook on, and writes its report as JSON.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import json
import logging
import time
from pathlib import Path

from gcs.flight.runner import FlyOptions, fly
from gcs.flight.timing import TickTiming
from gcs.mission import load_mission
from gcs.record.recorder import FlightRecorder


class GcPauses:
    """Python's cyclic collector stops the loop; how often, and for how long, per generation."""

    def __init__(self) -> None:
        self.pauses_ms: dict[int, list[float]] = {0: [], 1: [], 2: []}
        self._start = 0.0

    def __enter__(self) -> GcPauses:
        gc.callbacks.append(self._on_gc)
        return self

    def __exit__(self, *exc: object) -> None:
        gc.callbacks.remove(self._on_gc)

    def _on_gc(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._start = time.perf_counter()
        else:
            self.pauses_ms[info["generation"]].append((time.perf_counter() - self._start) * 1e3)

    def report(self) -> dict[str, dict[str, float]]:
        return {f"gen{g}": {"count": len(p), "max_ms": round(max(p, default=0.0), 3),
                            "total_ms": round(sum(p), 1)} for g, p in self.pauses_ms.items()}  # fmt: skip


async def _fly(args: argparse.Namespace) -> dict[str, object]:
    mission = load_mission(args.mission)
    n = 1 + len(mission.leaders) + len(mission.followers)
    timing = TickTiming(1.0 / mission.control_rate_hz)
    urls = tuple(f"udpin://127.0.0.1:{args.base_port + i}" for i in range(n))
    recorder = None
    if args.record is not None:
        recorder = FlightRecorder(args.record, {"mission": mission.name, "clock": "realtime"}, {})
    opts = FlyOptions(mission, lockstep=False, duration_s=args.duration, connect=urls, timing=timing,
                      recorder=recorder, separation_guard=not args.no_separation_guard)  # fmt: skip
    start = time.perf_counter()
    try:
        with GcPauses() as pauses:
            result = await fly(opts)
    finally:
        if recorder is not None:
            recorder.close()
    return {
        "aircraft": n,
        "phases": result.phases,
        "wall_s": time.perf_counter() - start,
        "timing": timing.report().as_dict(),
        "messages_lost": sum(m["lost"] for m in result.messages.values()),
        "gc_pauses": pauses.report(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", required=True)
    parser.add_argument("--base-port", type=int, required=True)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--record", type=Path, default=None, help="MCAP path (default: no recording)")
    parser.add_argument("--uvloop", action="store_true")
    parser.add_argument("--no-separation-guard", action="store_true", help="the paper's law untouched")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="gcs: %(message)s")
    if args.uvloop:
        import uvloop

        report = uvloop.run(_fly(args))
    else:
        report = asyncio.run(_fly(args))
    args.out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
