"""The mission's mock fleet as a process of its own, on the wall clock, until SIGTERM or SIGINT:

    python -m tools.netns_flight.fleet_process --mission triangle --host 10.231.2.1 \
        --bind 10.231.2.2 --api-base-port 14540 --fleet-base-port 14580

Vehicle i listens on BIND:FLEET_BASE_PORT+i and sends to HOST:API_BASE_PORT+i until its ground
station talks to it (then to whoever last did, as PX4 does): in the netns flight HOST is the
relay, which passes it on to aircraft i's agent. The same fleet `gcs fly --distributed` runs in
its own process (`gcs.autopilot.mock.mission_fleet`), without the GCS link.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import signal
import time

from gcs.autopilot.mock import mission_fleet
from gcs.flight.plan import flight_plan
from gcs.mission import load_mission

log = logging.getLogger(__name__)


async def run_fleet(args: argparse.Namespace) -> None:
    mission = load_mission(args.mission)
    plan = flight_plan(mission)
    fleet = mission_fleet(
        mission, plan, lockstep=False, api_base_port=args.api_base_port, fleet_base_port=args.fleet_base_port,
        gcs_link=False, seed=args.seed, host=args.host, bind_host=args.bind,
    )  # fmt: skip
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    started = time.monotonic()
    async with fleet:
        log.info("%d vehicles of %s on %s:%d+, sending to %s:%d+", len(plan), mission.name, args.bind,
                 args.fleet_base_port, args.host, args.api_base_port)  # fmt: skip
        # A crash of the simulation ends the process too, with its error, instead of a silent fleet.
        stopped = asyncio.create_task(stop.wait())
        crashed = asyncio.create_task(fleet.run_forever())
        try:
            done, _ = await asyncio.wait({stopped, crashed}, return_when=asyncio.FIRST_COMPLETED)
            if crashed in done:
                crashed.result()
        finally:
            for task in (stopped, crashed):
                task.cancel()
    # Starved of CPU, the simulation falls behind the wall clock and never catches up: the
    # difference is the time its vehicles stood still while their agents' clocks ran on.
    log.info("fleet stopped at simulated %.1f s after %.1f s of wall clock", fleet.sim_time_s,
             time.monotonic() - started)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.netns_flight.fleet_process", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--mission", default="triangle", help="a mission name or a TOML path")
    ap.add_argument("--host", required=True, help="where vehicle i sends first (its ground station's IP)")
    ap.add_argument("--bind", required=True, help="the IP its links listen on")
    ap.add_argument("--api-base-port", type=int, default=14540)
    ap.add_argument("--fleet-base-port", type=int, default=14580)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    asyncio.run(run_fleet(args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
