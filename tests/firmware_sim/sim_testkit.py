"""Test helpers: fleets on free UDP ports (engineers run suites concurrently, so never the PX4 defaults;
gcs.flight.free_ports picks them) and a fleet on its own thread for blocking clients."""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable, Coroutine, Iterator
from typing import Any, TypeVar

from sim_mav_client import Client

from firmware_sim.config import (
    ClockConfig,
    FleetConfig,
    NetworkConfig,
    VehicleConfig,
    default_spawn_ned_m,
)
from firmware_sim.counters import VehicleCounters
from firmware_sim.fleet import Fleet, VehicleTruth
from gcs.flight.free_ports import free_port_run

T = TypeVar("T")


def free_network(n_vehicles: int) -> NetworkConfig:
    """Loopback ports nobody else uses: client-side ports, fleet-side ports, a GCS port."""
    return NetworkConfig(
        api_remote_base_port=free_port_run(n_vehicles),
        api_local_base_port=free_port_run(n_vehicles),
        gcs_remote_port=free_port_run(1),
        gcs_local_base_port=free_port_run(n_vehicles),
    )


def fleet_config(n_vehicles: int, clock: ClockConfig | None = None, **vehicle: object) -> FleetConfig:
    """n default vehicles (2 m apart) on free ports; `vehicle` overrides VehicleConfig fields.
    Pre-arm passes at boot unless asked (PX4's 5 s wait has a test of its own)."""
    vehicle.setdefault("prearm_delay_s", 0.0)
    vehicles = tuple(
        VehicleConfig(spawn_ned_m=default_spawn_ned_m(i), **vehicle)  # type: ignore[arg-type]
        for i in range(n_vehicles)
    )
    return FleetConfig(vehicles=vehicles, network=free_network(n_vehicles),
                       clock=clock or ClockConfig())



class FleetThread:
    """A Fleet on its own event loop in a thread, so blocking pymavlink clients can talk to it."""

    def __init__(self, config: FleetConfig):
        self.config = config
        self.fleet = Fleet(config)
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)

    def __enter__(self) -> FleetThread:
        self._thread.start()
        self.call(self.fleet.start())
        return self

    def __exit__(self, *exc: object) -> None:
        self.call(self.fleet.stop())
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5)
        self._loop.close()

    def call(self, coro: Coroutine[Any, Any, T], timeout_s: float = 30.0) -> T:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout_s)

    def run(self, fn: Callable[[], T]) -> T:
        """Run fn on the fleet's loop (between simulation periods) and return its result."""
        async def wrapper() -> T:
            return fn()

        return self.call(wrapper())

    def truth(self, index: int) -> VehicleTruth:
        """Vehicle `index`'s truth between steps (read mid-step, from this thread, a position
        may be integrated but not yet put back on the ground)."""
        return self.run(lambda: self.fleet.truth(index))

    def counters(self, index: int) -> VehicleCounters:
        """Vehicle `index`'s counters between steps: one consistent snapshot."""
        return self.run(lambda: self.fleet.counters(index))

    def sim_time_s(self) -> float:
        return self.fleet.sim_time_s

    def wait_sim(self, dt_s: float) -> None:
        self.call(self.fleet.wait_sim_time(self.fleet.sim_time_s + dt_s), timeout_s=60)


@contextlib.contextmanager
def fleet_and_client(config: FleetConfig, index: int) -> Iterator[tuple[FleetThread, Client]]:
    """A running fleet and a pymavlink client on vehicle `index`'s API link, heartbeat seen."""
    client = Client(config.network.api_remote_base_port + index, sysid=index + 1)
    try:
        with FleetThread(config) as fleet:
            client.heartbeat()
            yield fleet, client
    finally:
        client.close()
