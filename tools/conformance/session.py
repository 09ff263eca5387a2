"""Start one autopilot, fly the script against it from a worker thread, measure the trace."""

from __future__ import annotations

import asyncio
import tempfile
from pathlib import Path
from typing import Any

from firmware_sim.config import ClockConfig, FleetConfig, HomeConfig, NetworkConfig, VehicleConfig
from firmware_sim.fleet import Fleet
from gcs.autopilot import SIH_DEFAULT_LOCATION
from gcs.autopilot.px4_sih import Px4SihFleet, find_px4_sih
from gcs.flight.free_ports import free_port_run
from gcs.flight.plan import AircraftPlan
from gcs.mission import load_mission
from gcs.mission.model import VehicleParams
from tools.conformance.client import Client, ScriptError
from tools.conformance.measures import measure


def airframe() -> VehicleParams:
    return load_mission("triangle").vehicle


async def run(
    kind: str, quick: bool = False, px4_sih_dir: Path | None = None, work_dir: Path | None = None
) -> dict[str, Any]:
    """Fly the script once against `kind` ("mock" or "px4-sih"); the figures of its trace."""
    vehicle = airframe()
    api, local = free_port_run(1), free_port_run(1)
    if kind == "mock":
        site = SIH_DEFAULT_LOCATION
        config = FleetConfig(
            (
                VehicleConfig(
                    mass_kg=vehicle.mass_kg, drag_n_s_m=vehicle.drag_n_s_m, hover_thrust=vehicle.hover_thrust
                ),
            ),
            home=HomeConfig(site.lat_deg, site.lon_deg, site.alt_m),
            network=NetworkConfig(api_remote_base_port=api, api_local_base_port=local, gcs_enabled=False),
            clock=ClockConfig(mode="realtime"),
        )
        autopilot: Any = Fleet(config)
    else:
        plan = (AircraftPlan("v1", 1, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0)),)
        work = work_dir or Path(tempfile.mkdtemp(prefix="conformance-px4-"))
        autopilot = Px4SihFleet(
            find_px4_sih(px4_sih_dir), plan, SIH_DEFAULT_LOCATION, vehicle, work, api, local, False
        )
    # Bound before the autopilot starts: a port picked free is only ours once bound, and PX4's
    # start-up takes seconds in which a parallel test may pick it too.
    client = Client(f"udpin:127.0.0.1:{api}", 1, vehicle.hover_thrust, quick)
    try:
        async with autopilot:
            try:
                trace = await asyncio.to_thread(client.run)
            except ScriptError as exc:
                raise ScriptError(f"{kind}: {exc}") from exc
    finally:
        client.m.close()
    return measure(trace)
