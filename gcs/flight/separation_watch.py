"""The closest any two aircraft came over the whole flight, take-off and landing included.

The figures of merit see the mission only; fleets collide in practice on the way up, in the
transit to the start points and on the way down. Once a period, from the telemetry the state
machines flew on (the mission's common frame), every pair of which at least one aircraft is off
the ground (EXTENDED_SYS_STATE; parked aircraft do not move) counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.mavlink import ids
from gcs.vehicle.state_machine import Vehicle


@dataclass(frozen=True)
class ClosestPair:
    distance_m: float
    pair: tuple[str, str]
    t_s: float
    phases: tuple[str, str]

    def as_summary(self) -> dict[str, object]:
        return {"distance_m": self.distance_m, "pair": list(self.pair), "t_s": self.t_s,
                "phases": list(self.phases)}  # fmt: skip


class SeparationWatch:
    def __init__(self) -> None:
        self.closest: ClosestPair | None = None

    def check(self, t_s: float, vehicles: dict[str, Vehicle]) -> None:
        names, pos, up = [], [], []
        for name, v in vehicles.items():
            tel = v.telemetry
            if tel.pos_ned_m is None or v.phase.terminal:
                continue
            names.append(name)
            pos.append(tel.pos_ned_m)
            up.append(tel.landed_state != ids.MAV_LANDED_STATE_ON_GROUND)
        found = closest_airborne_pair(names, np.asarray(pos), np.asarray(up))
        if found is None:
            return
        d, (a, b) = found
        if self.closest is None or d < self.closest.distance_m:
            phases = (vehicles[a].phase.value, vehicles[b].phase.value)
            self.closest = ClosestPair(d, (a, b), t_s, phases)


def closest_airborne_pair(
    names: list[str], pos_m: np.ndarray, airborne: np.ndarray
) -> tuple[float, tuple[str, str]] | None:
    """The closest two of `names` (positions (N, 3), one frame) of which at least one is off
    the ground; None with fewer than two or nobody up."""
    if len(names) < 2 or not airborne.any():
        return None
    i, j = np.triu_indices(len(names), k=1)
    keep = airborne[i] | airborne[j]
    i, j = i[keep], j[keep]
    d = np.linalg.norm(pos_m[i] - pos_m[j], axis=1)
    k = int(np.argmin(d))
    return float(d[k]), (names[i[k]], names[j[k]])
