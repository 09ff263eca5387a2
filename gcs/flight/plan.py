"""Where each aircraft starts: mission-frame start points to the fleet's shared NED frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.agents.kinematics import MissionFrame
from gcs.control.hierarchy import build_hierarchy
from gcs.mission.model import Mission

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AircraftPlan:
    name: str
    sysid: int  # PX4 SITL convention: vehicle i has sysid i + 1
    start_ned_m: Vec3  # start point, in the air
    spawn_ned_m: Vec3  # on the ground below it (for the mock fleet)


def flight_plan(mission: Mission) -> tuple[AircraftPlan, ...]:
    """Start points: l0 and the leaders at their initial positions, followers at their slots."""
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
    plans = []
    for i, (name, start) in enumerate(zip(mission.agent_names, starts, strict=True)):
        ned = frame.to_ned(start)
        plans.append(AircraftPlan(name, i + 1, tuple(map(float, ned)), (float(ned[0]), float(ned[1]), 0.0)))
    return tuple(plans)
