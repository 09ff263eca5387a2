"""The fleet's own benchmark (bench/bench_fleet.py, firmware_sim's) as figures for the runner."""

from __future__ import annotations

import asyncio
import os

from bench import bench_fleet
from bench.common import Figure


def run(quick: bool = False) -> list[Figure]:
    figures = []
    for n in (10,) if quick else (10, 100):
        for gcs_link in (True, False):
            load = os.getloadavg()[0]
            rtf = asyncio.run(bench_fleet._measure(n, 3.0 if quick else 10.0, gcs_link))
            link = "GCS link on" if gcs_link else "GCS link off"
            figures.append(Figure("fleet", f"{n} hovering vehicles, no client, {link}: real-time factor",
                                  rtf, "×", load_1m=load))  # fmt: skip
    return figures
