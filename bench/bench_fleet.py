"""Benchmark (not a test): real-time factor of N hovering vehicles with no client.

    .venv/bin/python bench/bench_fleet.py [--sim-seconds 10] [--counts 10 100]

Every vehicle is armed and taken off through its commander (as a MAVLink command would), then
the fleet runs unpaced (speed 1e6) with its default streams on both links, sending to free
loopback ports nobody reads. The figure is simulated seconds per wall second; the process's CPU
time is printed too, being what to compare on a machine shared with other jobs.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from firmware_sim.config import ClockConfig, NetworkConfig, fleet_of
from firmware_sim.fleet import Fleet
from gcs.flight.free_ports import free_port_run


async def _measure(n: int, sim_seconds: float, gcs: bool, physics: str = "compiled") -> float:
    network = NetworkConfig(
        api_remote_base_port=free_port_run(n),
        api_local_base_port=free_port_run(n),
        gcs_enabled=gcs,
        gcs_remote_port=free_port_run(1),
        gcs_local_base_port=free_port_run(n),
    )
    config = fleet_of(n, network=network, clock=ClockConfig(speed=1e6), physics=physics)
    async with Fleet(config) as fleet:
        await fleet.wait_sim_time(config.vehicles[0].prearm_delay_s + 0.1)  # PX4's pre-arm wait
        for vehicle in fleet.vehicles:
            assert vehicle.commander.arm(fleet.sim_time_us, force=False) == 0
            assert vehicle.commander.takeoff(None) == 0
        await fleet.wait_sim_time(fleet.sim_time_s + 9.0)  # 4 s on the ground, climbed, holding
        assert all(fleet.truth(i).pos_ned_m[2] < -2.0 for i in range(n)), "not hovering"
        sent_before = sum(fleet.counters(i).tx_datagrams for i in range(n))
        start_sim, start_wall, start_cpu = fleet.sim_time_s, time.perf_counter(), time.process_time()
        await fleet.wait_sim_time(start_sim + sim_seconds)
        wall = time.perf_counter() - start_wall
        cpu = time.process_time() - start_cpu
        sent = sum(fleet.counters(i).tx_datagrams for i in range(n)) - sent_before
    rtf = sim_seconds / wall
    print(
        f"{n:4d} vehicles, GCS link {'on ' if gcs else 'off'}, {physics} physics: "
        f"real-time factor {rtf:7.2f} "
        f"({sim_seconds:.0f} s simulated in {wall:.2f} s wall, {cpu:.2f} s CPU; "
        f"{sent / sim_seconds / n:.0f} datagrams per simulated second per vehicle)"
    )
    return rtf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    parser.add_argument("--counts", type=int, nargs="+", default=[10, 100])
    parser.add_argument("--physics", nargs="+", default=["compiled", "numpy"])
    args = parser.parse_args()
    print(
        f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, physics step "
        f"{dataclasses.fields(ClockConfig)[2].default} us"
    )
    for n in args.counts:
        for gcs in (True, False):
            for physics in args.physics:
                asyncio.run(_measure(n, args.sim_seconds, gcs, physics))


if __name__ == "__main__":
    main()
