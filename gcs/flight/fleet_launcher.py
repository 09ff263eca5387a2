"""Start the mission's mock fleet in-process (the default of `gcs fly` without --connect)."""

from __future__ import annotations

from collections.abc import Sequence

from firmware_sim.config import ClockConfig, FleetConfig, NetworkConfig, VehicleConfig
from firmware_sim.fleet import Fleet
from gcs.flight.plan import AircraftPlan
from gcs.mission.model import Mission


def mission_fleet(
    mission: Mission,
    plan: Sequence[AircraftPlan],
    lockstep: bool,
    api_base_port: int,
    fleet_base_port: int,
    gcs_link: bool,
    seed: int,
    refuse_arm: Sequence[str] = (),
) -> Fleet:
    """One simulated PX4 per aircraft, spawned on the ground below its start point.

    `refuse_arm` names aircraft whose pre-arm checks fail (to test a refused arm).
    """
    v = mission.vehicle
    vehicles = tuple(
        VehicleConfig(
            spawn_ned_m=p.spawn_ned_m,
            mass_kg=v.mass_kg,
            drag_n_s_m=v.drag_n_s_m,
            hover_thrust=v.hover_thrust,
            paper_disturbance=mission.disturbance.enabled,
            prearm_ok=p.name not in refuse_arm,
        )
        for p in plan
    )
    period_ms = round(1000 / mission.control_rate_hz)
    return Fleet(
        FleetConfig(
            vehicles=vehicles,
            network=NetworkConfig(
                api_remote_base_port=api_base_port,
                api_local_base_port=fleet_base_port,
                gcs_enabled=gcs_link,
            ),
            clock=ClockConfig(mode="lockstep" if lockstep else "realtime", lockstep_period_ms=period_ms),
            seed=seed,
        )
    )
