"""Where each aircraft starts: mission-frame start points to the fleet's shared NED frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.agents.kinematics import MissionFrame
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.landing_spots import landing_spots
from gcs.mission.model import Mission

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AircraftPlan:
    name: str
    sysid: int  # PX4 SITL convention: vehicle i has sysid i + 1
    start_ned_m: Vec3  # start point, in the air
    spawn_ned_m: Vec3  # on the ground below it, or beside it (for the mock fleet and PX4 SIH)


def flight_plan(mission: Mission, takeoff_wander_m: float = 0.0) -> tuple[AircraftPlan, ...]:
    """Start points: l0 and the leaders at their initial positions, followers at their slots;
    spawn points below them, or beside them where one would be below another
    (`gcs.flight.landing_spots`, the mission's [safety] barrier apart, plus twice
    `takeoff_wander_m`: how far the autopilot's own take-off may move each one sideways)."""
    h = build_hierarchy(mission)
    frame = MissionFrame(mission.formation_origin_alt_m)
    leaders = np.array([l.initial_position_m for l in mission.leaders])
    starts = np.concatenate(
        [
            np.array([mission.exogenous.initial_position_m]),
            leaders,
            leaders[h.leader_of_follower] + h.slot_offsets_m,
        ]
    )
    ned = np.array([frame.to_ned(s) for s in starts])
    # Take-off climbs straight up: no aircraft starts below another's start point
    spawns = landing_spots(ned, mission.safety.barrier_m + 2.0 * takeoff_wander_m)
    return tuple(
        AircraftPlan(name, i + 1, tuple(map(float, ned[i])), (float(spawns[i, 0]), float(spawns[i, 1]), 0.0))
        for i, name in enumerate(mission.agent_names)
    )
