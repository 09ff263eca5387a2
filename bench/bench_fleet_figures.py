"""The fleet's own benchmark (bench/bench_fleet.py, firmware_sim's) as figures for the runner."""

from __future__ import annotations

import asyncio
import os

from bench import bench_fleet
from bench.common import Figure, at_least


def run(quick: bool = False) -> list[Figure]:
    """Each fleet with the compiled physics step (the default) and with the numpy reference,
    alternating, so a change of load hits both alike."""
    figures = []
    for n in (10,) if quick else (10, 100):
        for gcs_link in (True, False):
            link = "GCS link on" if gcs_link else "GCS link off"
            rtf = {}
            for physics in ("compiled", "numpy"):
                load = os.getloadavg()[0]
                seconds = 3.0 if quick else 10.0
                rtf[physics] = asyncio.run(bench_fleet._measure(n, seconds, gcs_link, physics))
                judged = n == 100 and physics == "compiled"  # the target: 100 vehicles >= 10x
                met = at_least(rtf[physics], 10.0) if judged else None
                figures.append(Figure(
                    "fleet", f"{n} hovering vehicles, no client, {link}, {physics} physics: real-time factor",
                    rtf[physics], "×", "≥ 10" if judged else "", met, load_1m=load,
                ))  # fmt: skip
            ratio = rtf["compiled"] / rtf["numpy"]
            figures.append(Figure("fleet", f"{n} vehicles, {link}: compiled / numpy physics", ratio, "×"))
    return figures
