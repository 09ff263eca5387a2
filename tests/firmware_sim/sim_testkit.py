"""Free UDP ports for tests: engineers run suites concurrently, so never the PX4 defaults."""

from __future__ import annotations

import random
import socket

from firmware_sim.config import (
    ClockConfig,
    FleetConfig,
    NetworkConfig,
    VehicleConfig,
    default_spawn_ned_m,
)


def _free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_port_block(n: int) -> int:
    """First port of n consecutive UDP ports that are free on 127.0.0.1 right now."""
    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(20000, 60000 - n)
        if all(_free(base + i) for i in range(n)):
            return base
    raise RuntimeError("no free block of UDP ports")


def free_network(n_vehicles: int) -> NetworkConfig:
    """Loopback ports nobody else uses: client-side ports, fleet-side ports, a GCS port."""
    return NetworkConfig(
        api_remote_base_port=free_port_block(n_vehicles),
        api_local_base_port=free_port_block(n_vehicles),
        gcs_remote_port=free_port_block(1),
        gcs_local_base_port=free_port_block(n_vehicles),
    )


def fleet_config(n_vehicles: int, clock: ClockConfig | None = None, **vehicle: object) -> FleetConfig:
    """n default vehicles (2 m apart) on free ports; `vehicle` overrides VehicleConfig fields."""
    vehicles = tuple(
        VehicleConfig(spawn_ned_m=default_spawn_ned_m(i), **vehicle)  # type: ignore[arg-type]
        for i in range(n_vehicles)
    )
    return FleetConfig(vehicles=vehicles, network=free_network(n_vehicles),
                       clock=clock or ClockConfig())

