"""Actual geofence breaches: once a period, every aircraft flying its part (to its start
point, holding it, in the mission) beyond the mission's fence is named once; the loop lands it
(and whoever steers by it), or the whole fleet (`[geofence] breach_action`)."""

from __future__ import annotations

import logging

import numpy as np

from gcs.agents.kinematics import MissionFrame
from gcs.control.geofence import Fence
from gcs.mission.model import Mission
from gcs.vehicle.config import Phase
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)
_WATCHED = (Phase.GOTO_START, Phase.READY, Phase.MISSION)  # take-off and landing cross the floor


def mission_fence(mission: Mission) -> Fence | None:
    """The mission's [geofence] in the paper frame (z from the formation origin), or None."""
    g, s = mission.geofence, mission.safety
    if not g.enabled:
        return None
    alt = mission.formation_origin_alt_m
    return Fence(g.floor_m - alt, g.ceiling_m - alt, g.radius_m, g.margin_m, s.gamma_1_s,
                 mission.vehicle.drag_per_mass_1_s)  # fmt: skip


class FenceWatch:
    def __init__(self, fence: Fence, frame: MissionFrame) -> None:
        self.fence, self._frame = fence, frame
        self.breached: dict[str, tuple[float, list[float]]] = {}  # name: (t_s, paper-frame position)

    def check(self, t_s: float, vehicles: dict[str, Vehicle]) -> list[str]:
        """The aircraft that crossed the fence since the last check."""
        names = [n for n, v in vehicles.items() if v.phase in _WATCHED and v.telemetry.pos_ned_m is not None
                 and v.telemetry.vel_ned_m_s is not None and n not in self.breached]  # fmt: skip
        if not names:
            return []
        pos = np.array([vehicles[n].telemetry.pos_ned_m for n in names])
        vel = np.array([vehicles[n].telemetry.vel_ned_m_s for n in names])
        paper = np.array([k.pos_m for k in self._frame.from_ned_rows(pos, vel)])
        out = [n for n, beyond in zip(names, self.fence.outside(paper), strict=True) if beyond]
        for n in out:
            p = paper[names.index(n)]
            self.breached[n] = (t_s, p.tolist())
            log.error("%s crossed the geofence at (%.2f, %.2f, %.2f) m (paper frame)", n, *p)
        return out
