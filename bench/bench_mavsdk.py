"""Benchmark 6: highest sustained offboard setpoint rate to N vehicles, MAVSDK against gcs's link.

One mock fleet (firmware_sim, real time, in this process) serves both clients, one after the
other, each a child process (`bench.setpoint_client`) that pushes SET_ATTITUDE_TARGET to every
vehicle as fast as it can for a few seconds. The rate is what the fleet accepted (its
`setpoints_accepted` counters) per second of the client's sending window; MAVSDK's own 20 Hz
re-sends per vehicle are in its count. The ratio is MAVSDK over gcs.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from bench.common import REPO, Figure
from firmware_sim.config import ClockConfig, FleetConfig, NetworkConfig, fleet_of
from firmware_sim.fleet import Fleet
from gcs.flight.free_ports import free_port_run

CLIENT_LIMIT_S = 60.0


async def _client(kind: str, fleet: Fleet, n: int, seconds: float, out: Path) -> dict[str, float]:
    accepted0 = sum(fleet.counters(i).setpoints_accepted for i in range(n))
    port = fleet.config.network.api_remote_base_port
    log_path = out.with_suffix(".log")
    with log_path.open("wb") as log:  # MAVSDK logs every discovery to stdout
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "bench.setpoint_client", "--client", kind, "--base-port", str(port),
            "--vehicles", str(n), "--seconds", str(seconds), "--out", str(out), cwd=REPO,
            env={**os.environ, "PYTHONPATH": str(REPO)}, stdout=log, stderr=asyncio.subprocess.STDOUT,
        )  # fmt: skip
        try:
            await asyncio.wait_for(proc.wait(), CLIENT_LIMIT_S)
        finally:
            if proc.returncode is None:
                proc.kill()
                await proc.wait()
    if proc.returncode != 0:
        tail = log_path.read_text(errors="replace")[-500:]
        raise RuntimeError(f"{kind} client exited with {proc.returncode}: {tail}")
    await asyncio.sleep(0.2)  # let the fleet read what is still queued
    accepted = sum(fleet.counters(i).setpoints_accepted for i in range(n)) - accepted0
    report = json.loads(out.read_text())
    wall = report["wall_s"]
    return {"sent": report["sent"], "wall_s": wall, "accepted": accepted,
            "accepted_per_s": accepted / wall, "sent_per_s": report["sent"] / wall}  # fmt: skip


async def _measure(n: int, seconds: float, folder: Path) -> dict[str, dict[str, float]]:
    network = NetworkConfig(api_remote_base_port=free_port_run(n), api_local_base_port=free_port_run(n),
                            gcs_enabled=False)  # fmt: skip
    config: FleetConfig = fleet_of(n, network=network, clock=ClockConfig(mode="realtime"))
    async with Fleet(config) as fleet:
        await fleet.wait_sim_time(0.2)
        return {
            kind: await _client(kind, fleet, n, seconds, folder / f"{kind}-{n}.json")
            for kind in ("gcs", "mavsdk")
        }


def run(quick: bool = False) -> list[Figure]:
    figures: list[Figure] = []
    seconds = 2.0 if quick else 4.0
    with tempfile.TemporaryDirectory() as tmp:
        for n in (10,) if quick else (10, 100):
            load = os.getloadavg()[0]
            started = time.monotonic()
            try:
                r = asyncio.run(_measure(n, seconds, Path(tmp)))
            except (RuntimeError, TimeoutError) as exc:
                figures.append(Figure("6 vs MAVSDK", f"{n} vehicles", None, "", detail={"error": str(exc)}))
                continue
            gcs, mav = r["gcs"]["accepted_per_s"], r["mavsdk"]["accepted_per_s"]
            gcs_sent, mav_sent = r["gcs"]["sent_per_s"], r["mavsdk"]["sent_per_s"]
            detail = {**{f"{k}_{f}": round(v, 1) for k, d in r.items() for f, v in d.items()},
                      "bench_wall_s": round(time.monotonic() - started, 1)}  # fmt: skip
            figures += [
                Figure("6 vs MAVSDK", f"{n} vehicles: gcs link, setpoints accepted/s", gcs, "/s", "", None,
                       load, detail),
                Figure("6 vs MAVSDK", f"{n} vehicles: MAVSDK offboard, setpoints accepted/s", mav, "/s", "",
                       None, load),
                Figure("6 vs MAVSDK", f"{n} vehicles: MAVSDK / gcs, accepted by the fleet",
                       mav / gcs if gcs else None, "×", "", None, load),
                Figure("6 vs MAVSDK", f"{n} vehicles: MAVSDK / gcs, sent by the client",
                       mav_sent / gcs_sent if gcs_sent else None, "×", "", None, load),
            ]  # fmt: skip
    return figures
