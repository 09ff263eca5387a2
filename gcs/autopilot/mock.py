"""The mission's mock fleet, in-process: the default autopilot of `gcs fly`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from firmware_sim.config import (
    ClockConfig,
    FleetConfig,
    HomeConfig,
    LinkImpairment,
    NetworkConfig,
    VehicleConfig,
)
from firmware_sim.fleet import Fleet
from gcs.autopilot import spawn_world
from gcs.flight.plan import AircraftPlan
from gcs.mission.model import Mission

# The mock as the paper's model: no actuation delay, no motor lag, no estimator error (its
# PX4 SIH defaults otherwise; docs/px4-conformance.md).
IDEAL_AIRFRAME = {"att_delay_s": 0.0, "motor_tau_s": 0.0, "velocity_error_m_s": 0.0, "tilt_error_deg": 0.0}


def fleet_vehicles(
    mission: Mission, plan: Sequence[AircraftPlan], refuse_arm: Sequence[str] = (), ideal: bool = False,
    params: Mapping[str, Mapping[str, float]] | None = None,
) -> tuple[VehicleConfig, ...]:
    """The mission's airframe per aircraft, spawned on the ground below its start point; as PX4
    SIH measures, or (`ideal`) as the paper models it."""
    v = mission.vehicle
    return tuple(
        VehicleConfig(
            spawn_ned_m=p.spawn_ned_m,
            mass_kg=v.mass_kg,
            drag_n_s_m=v.drag_n_s_m,
            hover_thrust=v.hover_thrust,
            paper_disturbance=mission.disturbance.enabled,
            prearm_ok=p.name not in refuse_arm,
            params=tuple((params or {}).get(p.name, {}).items()),
            **(IDEAL_AIRFRAME if ideal else {}),  # type: ignore[arg-type]
        )
        for p in plan
    )


def vehicle_config_toml(mission: Mission, plan: Sequence[AircraftPlan]) -> str:
    """The same fleet as a `firmware-sim --vehicle-config` file (docs/firmware_sim.md layout).

    Run the mission's fleet in its own process with
    `firmware-sim run --vehicle-config FILE --base-port P --local-base-port Q --no-gcs` and fly
    it with `gcs fly --connect udpin://127.0.0.1:P+i ...`.
    """
    vehicles = fleet_vehicles(mission, plan)
    first = vehicles[0]
    site = fleet_site(mission)
    lines = [
        f"# firmware-sim vehicle config for mission {mission.name!r}: {len(vehicles)} vehicles",
        "[home]  # the mission's site: spawn points are NED from here",
        f"lat_deg = {site.lat_deg!r}",
        f"lon_deg = {site.lon_deg!r}",
        f"alt_m = {site.alt_m!r}",
        "",
        "[defaults]",
        f"mass_kg = {first.mass_kg!r}",
        f"drag_n_s_m = {first.drag_n_s_m!r}",
        f"hover_thrust = {first.hover_thrust!r}",
        f"paper_disturbance = {'true' if first.paper_disturbance else 'false'}",
    ]
    for p, vc in zip(plan, vehicles, strict=True):
        x, y, z = vc.spawn_ned_m
        lines += ["", f"[[vehicles]]  # {p.name}, sysid {p.sysid}", f"spawn_ned_m = [{x!r}, {y!r}, {z!r}]"]
    return "\n".join(lines) + "\n"


def fleet_site(mission: Mission) -> HomeConfig:
    """The mock's world is around `spawn_world`: where the spawn points are given."""
    world = spawn_world(mission)
    return HomeConfig(world.lat_deg, world.lon_deg, world.alt_m)


def mission_fleet(
    mission: Mission,
    plan: Sequence[AircraftPlan],
    lockstep: bool,
    api_base_port: int,
    fleet_base_port: int,
    gcs_link: bool,
    seed: int,
    refuse_arm: Sequence[str] = (),
    ideal: bool = False,
    link_impairment: LinkImpairment | None = None,
    params: Mapping[str, Mapping[str, float]] | None = None,
    host: str = NetworkConfig.host,
    bind_host: str = NetworkConfig.bind_host,
    signing_key: bytes | None = None,
    lockstep_timeout_ms: int | None = None,
) -> Fleet:
    """One simulated PX4 per aircraft, spawned on the ground below its start point.

    `refuse_arm` names aircraft whose pre-arm checks fail (to test a refused arm); `ideal`
    flies the paper's model instead of PX4 SIH's measured airframe and estimator;
    `link_impairment` impairs every aircraft's links, seeded by `seed`; `params`: per aircraft,
    PX4 parameters as if stored in its flash (a test's low battery, say); `host`: where the
    vehicles' API links send until their ground station talks, `bind_host`: where they listen;
    `signing_key`: MAVLink 2 signing on every vehicle's links (firmware_sim.config.FleetConfig);
    `lockstep_timeout_ms`: how long a period waits for every answer before it steps on (None:
    firmware_sim's default).
    """
    vehicles = fleet_vehicles(mission, plan, refuse_arm, ideal, params)
    if link_impairment is not None:
        vehicles = tuple(link_impairment.applied_to(v) for v in vehicles)
    period_ms = round(1000 / mission.control_rate_hz)
    return Fleet(
        FleetConfig(
            vehicles=vehicles,
            home=fleet_site(mission),
            network=NetworkConfig(
                host=host,
                bind_host=bind_host,
                api_remote_base_port=api_base_port,
                api_local_base_port=fleet_base_port,
                gcs_enabled=gcs_link,
            ),
            # Held at t = 0 until the ground station listens: what it sees is then the same
            # every run, however long it took to start (impaired links draw per datagram).
            clock=ClockConfig(
                mode="lockstep" if lockstep else "realtime",
                lockstep_period_ms=period_ms,
                lockstep_hold_at_start=True,
                lockstep_timeout_ms=lockstep_timeout_ms or ClockConfig.lockstep_timeout_ms,
            ),
            seed=seed,
            signing_key=signing_key,
        )
    )


class MockFleet:
    """`mission_fleet` behind the autopilot door: aircraft i is on udpin 127.0.0.1:base + i."""

    lockstep_capable = True

    def __init__(self, fleet: Fleet, api_base_port: int) -> None:
        self.fleet = fleet
        self.urls = tuple(f"udpin://127.0.0.1:{api_base_port + i}" for i in range(len(fleet.vehicles)))

    async def __aenter__(self) -> MockFleet:
        await self.fleet.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.fleet.stop()

    def kill(self, index: int) -> None:
        self.fleet.kill(index)

    @property
    def lockstep_timeouts(self) -> int | None:
        """Periods stepped on without every vehicle's answer; None on the wall clock."""
        return self.fleet.lockstep.timeouts if self.fleet.config.clock.mode == "lockstep" else None
