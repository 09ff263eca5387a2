"""How close the aircraft really came, where the simulator can say: PX4 SIH's ground truth.

The ground station flies on each autopilot's estimate, and `gcs.flight.separation_watch`
measures the estimates. PX4 SIH's estimates are off the truth (horizontally 0.1-0.2 m, vertically
by a per-vehicle offset of up to 0.7 m: docs/px4-sih.md), so two aircraft may be closer, or
further apart, than the estimates say. PX4 SIH streams HIL_STATE_QUATERNION from its simulated
airframe, not its estimator, on a link of its own (`gcs.autopilot.sih_truth`); this watch
reads it and measures the same closest pair on the truth, placed in the mission frame
through the site. It only measures: nothing the ground station does reads it.
"""

from __future__ import annotations

import logging

import numpy as np

from flightmath.geodesy import MapProjection
from gcs.autopilot.sih_truth import SihTruthLinks
from gcs.flight.separation_watch import ClosestPair, closest_airborne_pair
from gcs.mavlink import ids
from gcs.vehicle.config import Phase
from gcs.vehicle.frames import SiteReference
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)


class _ErrorStats:
    """Running figures of one aircraft's estimate minus its truth (north, east, down)."""

    def __init__(self) -> None:
        self.count = 0
        self.horizontal_sq_sum = self.horizontal_max = self.down_sum = self.down_max_abs = 0.0

    def add(self, err_ned_m: np.ndarray) -> None:
        horizontal = float(np.hypot(err_ned_m[0], err_ned_m[1]))
        self.count += 1
        self.horizontal_sq_sum += horizontal * horizontal
        self.horizontal_max = max(self.horizontal_max, horizontal)
        self.down_sum += float(err_ned_m[2])
        self.down_max_abs = max(self.down_max_abs, abs(float(err_ned_m[2])))

    def as_summary(self) -> dict[str, float]:
        return {
            "horizontal_rms_m": (self.horizontal_sq_sum / self.count) ** 0.5,
            "horizontal_max_m": self.horizontal_max,
            "down_mean_m": self.down_sum / self.count,
            "down_max_abs_m": self.down_max_abs,
        }


class TruthWatch:
    """The closest pair of the flight on the simulator's truth (names in fleet order)."""

    def __init__(self, names: list[str], truth: SihTruthLinks, site: SiteReference) -> None:
        self.names, self.truth, self.site = names, truth, site
        self.closest: ClosestPair | None = None
        self.closest_in_mission: ClosestPair | None = None  # both flying the formation (the guard's)
        self._errors = {n: _ErrorStats() for n in names}
        self._projection: MapProjection | None = None  # the site's, once it is known

    def check(self, t_s: float, vehicles: dict[str, Vehicle]) -> None:
        if self._projection is None:
            if self.site.site is None:
                return
            self._projection = MapProjection(self.site.site)
        projection = self._projection
        names, pos, up = [], [], []
        for index, name in enumerate(self.names):
            v, latest = vehicles[name], self.truth.latest(index)
            if latest is None or v.phase.terminal:
                continue
            names.append(name)
            pos.append(projection.project(latest))
            up.append(v.telemetry.landed_state != ids.MAV_LANDED_STATE_ON_GROUND)
            if up[-1] and v.telemetry.pos_ned_m is not None:
                self._errors[name].add(np.subtract(v.telemetry.pos_ned_m, pos[-1]))
        found = closest_airborne_pair(names, np.asarray(pos), np.asarray(up))
        if found is None:
            return
        d, (a, b) = found
        if self.closest is None or d < self.closest.distance_m:
            self.closest = ClosestPair(d, (a, b), t_s, (vehicles[a].phase.value, vehicles[b].phase.value))
        in_mission = [k for k, n in enumerate(names) if vehicles[n].phase is Phase.MISSION]
        found = closest_airborne_pair([names[k] for k in in_mission], np.asarray(pos)[in_mission],
                                      np.ones(len(in_mission), dtype=bool))  # fmt: skip
        best = self.closest_in_mission
        if found is not None and (best is None or found[0] < best.distance_m):
            self.closest_in_mission = ClosestPair(found[0], found[1], t_s, ("mission", "mission"))

    def summary(self) -> dict[str, object] | None:
        """The closest pair on the truth and, per aircraft in the air, how far its estimate
        was off the truth (north, east, down in the mission frame)."""
        if self.closest is None:
            if not self.truth.heard:
                log.warning("no ground truth heard from the simulator's truth links")
            return None
        errors = {name: e.as_summary() for name, e in self._errors.items() if e.count}
        mission = None if self.closest_in_mission is None else self.closest_in_mission.as_summary()
        return {**self.closest.as_summary(), "in_mission": mission, "estimate_error": errors}
