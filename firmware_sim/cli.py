"""`firmware-sim`: run a mock PX4 fleet until Ctrl-C / SIGTERM. Thin: parse, log, call the library."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import signal
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.logging import RichHandler

from firmware_sim.config import (
    ClockConfig,
    FleetConfig,
    HomeConfig,
    LinkImpairment,
    NetworkConfig,
    VehicleConfig,
    default_spawn_ned_m,
)
from firmware_sim.config_toml import ConfigError, load
from firmware_sim.fleet import Fleet
from firmware_sim.impairment_config import ImpairmentError, link_impairment
from mavframe.signing import load_key

log = logging.getLogger("firmware_sim")
app = typer.Typer(add_completion=False, help=__doc__)
STATUS_EVERY_S = 10.0
IMPAIRMENT_OPTIONS = {
    "loss_prob": "--loss",
    "burst_len": "--burst-len",
    "latency_ms": "--latency-ms",
    "jitter_ms": "--jitter-ms",
    "duplicate_prob": "--duplicate",
    "reorder_prob": "--reorder",
    "direction": "--direction",
}


def build_config(
    vehicles: int | None,
    vehicle_config: Path | None,
    network: NetworkConfig,
    clock: ClockConfig,
    seed: int | None,
    link: LinkImpairment | None,
) -> FleetConfig:
    """CLI options over the vehicle file over defaults; impairment options apply to all, in
    their direction(s)."""
    listed: tuple[VehicleConfig, ...] = ()
    home, file_seed, key_file = HomeConfig(), None, None
    make_default = lambda i: VehicleConfig(spawn_ned_m=default_spawn_ned_m(i))  # noqa: E731
    if vehicle_config is not None:
        loaded = load(vehicle_config)
        listed, home, file_seed, make_default = (
            loaded.vehicles,
            loaded.home,
            loaded.seed,
            loaded.default_vehicle,
        )
        key_file = loaded.signing_key_file
    n = vehicles if vehicles is not None else max(len(listed), 1)
    fleet = tuple(listed[i] if i < len(listed) else make_default(i) for i in range(n))
    if link is not None:
        fleet = tuple(link.applied_to(v) for v in fleet)
    key = None if key_file is None else load_key(key_file)  # --signing-key, given, replaces it
    return FleetConfig(
        fleet, home, network, clock, seed if seed is not None else file_seed or 0, signing_key=key
    )


async def _serve(config: FleetConfig) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with Fleet(config) as fleet:
        net = config.network
        gcs = f"GCS links to {net.host}:{net.gcs_remote_port}" if net.gcs_enabled else "no GCS"
        log.info(
            "%d vehicles: API links send to %s:%d+i, %s; clock %s x%g",
            len(fleet.vehicles),
            net.host,
            net.api_remote_base_port,
            gcs,
            config.clock.mode,
            config.clock.speed,
        )
        wall0, sim0 = time.monotonic(), fleet.sim_time_s
        runner = asyncio.create_task(fleet.run_forever())
        while not stop.is_set() and not runner.done():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), STATUS_EVERY_S)
            wall = time.monotonic() - wall0
            log.info(
                "sim time %.1f s, real-time factor %.2f",
                fleet.sim_time_s,
                (fleet.sim_time_s - sim0) / max(wall, 1e-9),
            )
        if runner.done():
            runner.result()  # surface a crash of the simulation loop
        runner.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await runner
    log.info("stopped cleanly")


@app.command()
def run(
    vehicles: Annotated[int | None, typer.Option(min=1, help="number of vehicles")] = None,
    host: Annotated[str, typer.Option(help="where the links send to")] = "127.0.0.1",
    bind: Annotated[str, typer.Option(help="address the vehicles bind")] = "127.0.0.1",
    base_port: Annotated[int, typer.Option(help="vehicle i's API link sends to this + i")] = 14540,
    local_base_port: Annotated[
        int | None, typer.Option(help="API link i binds this + i (default base-port + 40)")
    ] = None,
    gcs_port: Annotated[int, typer.Option(help="every GCS link sends here")] = 14550,
    gcs_local_base_port: Annotated[int, typer.Option(help="GCS link i binds this + i")] = 18570,
    no_gcs: Annotated[bool, typer.Option("--no-gcs", help="no GCS links")] = False,
    clock: Annotated[str, typer.Option(help="realtime | lockstep")] = "realtime",
    speed: Annotated[float, typer.Option(min=0.001, help="sim time per wall time")] = 1.0,
    seed: Annotated[int | None, typer.Option(help="seed (impairments)")] = None,
    vehicle_config: Annotated[Path | None, typer.Option(help="vehicle config TOML")] = None,
    loss: Annotated[float | None, typer.Option(help="fraction of datagrams lost, [0, 1)")] = None,
    burst_len: Annotated[
        float | None, typer.Option(help="mean datagrams lost in a row (1: independent)")
    ] = None,
    latency_ms: Annotated[float | None, typer.Option(help="delay of every datagram")] = None,
    jitter_ms: Annotated[float | None, typer.Option(help="plus a uniform delay in [0, J] ms")] = None,
    duplicate: Annotated[float | None, typer.Option(help="duplication probability")] = None,
    reorder: Annotated[float | None, typer.Option(help="chance a datagram goes after the next one")] = None,
    direction: Annotated[
        str,
        typer.Option(
            help="where the impairments act: down (what vehicles send), up (what they receive), both"
        ),
    ] = "down",
    lockstep_period_ms: Annotated[int, typer.Option(min=1)] = 20,
    lockstep_timeout_ms: Annotated[int, typer.Option(min=1)] = 500,
    lockstep_hold_at_start: Annotated[
        bool, typer.Option(help="lockstep: simulate nothing until every vehicle's client answers")
    ] = False,
    physics_step_us: Annotated[int, typer.Option(min=100, max=4000)] = 2500,
    signing_key: Annotated[
        Path | None,
        typer.Option(help="MAVLink 2 signing on every link: a file of 64 hex characters, mode 600"),
    ] = None,
    physics: Annotated[
        str, typer.Option(help="compiled (numba) or numpy (the reference it is tested against)")
    ] = "compiled",
    log_level: Annotated[str, typer.Option()] = "INFO",
) -> None:
    """Run N mock PX4 vehicles (MAVLink 2 over UDP, PX4 SITL ports) until Ctrl-C / SIGTERM.

    See docs/firmware_sim.md and docs/lockstep.md.
    """
    logging.basicConfig(
        level=log_level.upper(), format="%(message)s", handlers=[RichHandler(show_path=False)]
    )
    if clock not in ("realtime", "lockstep"):
        raise typer.BadParameter("realtime or lockstep", param_hint="--clock")
    try:
        link = link_impairment(
            direction,
            loss=loss,
            burst_len=burst_len,
            latency_ms=latency_ms,
            jitter_ms=jitter_ms,
            duplicate=duplicate,
            reorder=reorder,
        )
    except ImpairmentError as exc:
        log.error("%s: expected %s, got %r", IMPAIRMENT_OPTIONS[exc.key], exc.expected, exc.value)
        raise typer.Exit(2) from None
    network = NetworkConfig(
        host=host,
        bind_host=bind,
        api_remote_base_port=base_port,
        api_local_base_port=base_port + 40 if local_base_port is None else local_base_port,
        gcs_enabled=not no_gcs,
        gcs_remote_port=gcs_port,
        gcs_local_base_port=gcs_local_base_port,
    )
    clock_config = ClockConfig(
        clock,
        speed,
        physics_step_us,
        lockstep_period_ms,  # type: ignore[arg-type]
        lockstep_timeout_ms,
        lockstep_hold_at_start,
    )
    try:
        config = build_config(vehicles, vehicle_config, network, clock_config, seed, link)
        if signing_key is not None:
            config = dataclasses.replace(config, signing_key=load_key(signing_key))
        config = dataclasses.replace(config, physics=physics)  # type: ignore[arg-type]
    except (ConfigError, ValueError) as exc:  # SigningKeyError included
        log.error("%s", exc)
        raise typer.Exit(2) from None
    asyncio.run(_serve(config))


def main() -> None:
    # `firmware-sim run ...` is accepted too: there is one command, so its name is optional.
    if len(sys.argv) > 1 and sys.argv[1] == "run":
        del sys.argv[1]
    app()


if __name__ == "__main__":
    main()
