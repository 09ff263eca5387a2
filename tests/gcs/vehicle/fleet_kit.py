"""Runs gcs Vehicles against the real firmware_sim Fleet over UDP on 127.0.0.1, in lockstep.

Ports: our udpin links are bound first on a random free block and kept (no race); the fleet's
own random block is retried when one of its ports is taken. Never the PX4 defaults: other engineers
run suites on this machine at the same time.
"""

from __future__ import annotations

import contextlib
import random
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

# Submodules, not the package: the shared editable install predates firmware_sim/__init__.py,
# so `firmware_sim` may import as a namespace package without its re-exports.
from firmware_sim.config import ClockConfig, FleetConfig, HomeConfig, NetworkConfig
from firmware_sim.config import VehicleConfig as SimVehicleConfig
from firmware_sim.fleet import Fleet
from firmware_sim.geo import site_of
from gcs.clock import Clock, SimClock, WallClock
from gcs.mavlink.channel import FrameTap
from gcs.vehicle.config import Phase, VehicleConfig
from gcs.vehicle.driver import LockstepDriver, RealtimeDriver, VehicleLink
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.state_machine import Vehicle


async def _open_block(
    configs: list[VehicleConfig], clock: Clock, tap: FrameTap | None, rng: random.Random
) -> tuple[int, list[VehicleLink]]:
    """Vehicle links listening (udpin) on consecutive free ports, as PX4 SITL's 14540+i; the
    mission frame is the fleet's world frame (its site), so truth and telemetry compare."""
    site = SiteReference(site=site_of(HomeConfig()))
    for _ in range(100):
        base, links = rng.randrange(20000, 60000 - len(configs)), []
        try:
            for i, cfg in enumerate(configs):
                url, frame = f"udpin://127.0.0.1:{base + i}", VehicleFrame(cfg.name, site)
                links.append(await VehicleLink.open(url, cfg, clock, tap, frame=frame))
            return base, links
        except OSError:
            for link in links:
                link.close()
    raise RuntimeError("no free block of UDP ports for the client links")


@dataclass
class FleetFlight:
    fleet: Fleet
    clock: Clock
    links: list[VehicleLink]
    driver: LockstepDriver | RealtimeDriver

    @property
    def vehicles(self) -> list[Vehicle]:
        return [link.vehicle for link in self.links]

    async def run_until(self, done: Callable[[float], bool], max_sim_s: float) -> float:
        """Fly period by period until done(t) holds (checked before each tick)."""
        t_s = self.clock.now_s()
        while t_s < max_sim_s:
            t_s = await self.driver.next_period()
            if done(t_s):
                return t_s
            self.driver.finish_period(t_s)
        raise AssertionError(f"not done after {max_sim_s} s: {[v.phase for v in self.vehicles]}")


@contextlib.asynccontextmanager
async def fleet_flight(
    sim_vehicles: list[SimVehicleConfig],
    gcs_vehicles: list[VehicleConfig],
    realtime_speed: float | None = None,  # None: lockstep
    tap: FrameTap | None = None,
) -> AsyncIterator[FleetFlight]:
    rng = random.Random()
    n = len(sim_vehicles)
    clock: Clock = SimClock() if realtime_speed is None else WallClock()
    client_base, links = await _open_block(gcs_vehicles, clock, tap, rng)
    if realtime_speed is None:
        # held at start, as `gcs fly`'s fleet: without it the periods paced through before our
        # first answer vary with the machine's load, and so does the whole flight (docs/lockstep.md)
        sim_clock = ClockConfig(mode="lockstep", lockstep_hold_at_start=True)
    else:
        sim_clock = ClockConfig(mode="realtime", speed=realtime_speed)
    try:
        fleet = None
        for _ in range(20):
            fleet_base = rng.randrange(20000, 60000 - n)  # a taken port fails start(): retry
            network = NetworkConfig(
                api_remote_base_port=client_base, api_local_base_port=fleet_base, gcs_enabled=False
            )
            config = FleetConfig(tuple(sim_vehicles), network=network, clock=sim_clock)
            fleet = Fleet(config)
            try:
                await fleet.start()
                break
            except OSError:
                fleet = None
        assert fleet is not None, "no free block of UDP ports for the fleet"
        try:
            if isinstance(clock, SimClock):
                driver: LockstepDriver | RealtimeDriver = LockstepDriver(links, clock)
            else:
                driver = RealtimeDriver(links, clock, rate_hz=50.0)
            yield FleetFlight(fleet, clock, links, driver)
        finally:
            await fleet.stop()
    finally:
        for link in links:
            link.close()


def all_in(vehicles: list[Vehicle], *phases: Phase) -> bool:
    return all(v.phase in phases for v in vehicles)
