"""The transit guard's stage of every period (gcs.control.transit_guard), before the vehicles
send their setpoints: each aircraft the autopilot flies to a point (GOTO_START, READY,
CLEARING) gets the velocity that keeps it clear of every other aircraft with a position, or
None, and then its position setpoint flies as before. On with the separation guard.

Each spell of guarding (an aircraft changed period after period) is an event in the record when
it ends, with its length and largest change; the summary has the periods per aircraft. An agent
process (`gcs agent`) also keeps clear of the aircraft other processes fly, from their states on
the bus before the mission (gcs.flight.transit_peers); in the mission, of its own only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.control.transit_guard import TransitParams, transit_velocities
from gcs.mission.model import SafetyConfig
from gcs.record.flight_log import FlightLog
from gcs.vehicle.state_machine import Vehicle

F64 = NDArray[np.float64]


@dataclass
class _Spell:
    since_s: float
    periods: int = 0
    max_change_m_s: float = 0.0


class TransitGuard:
    def __init__(self, config: SafetyConfig, flog: FlightLog) -> None:
        # Half the mission's γ: with the single-integrator rows (τ = 0) a pair sent head-on
        # overshot the barrier by 0.049 m at γ (mock, lockstep), none at γ/2. Transit has time
        # to spare. τ (the rows' lag) is the mission's, by default PX4 SIH's measured answer.
        self.params = TransitParams(
            config.barrier_m, config.gamma_1_s / 2, config.range_m, response_s=config.transit_response_s
        )
        self._flog = flog
        self._spells: dict[str, _Spell] = {}
        self.periods: dict[str, int] = {}  # periods each aircraft flew the guard's velocity
        self.infeasible: dict[str, int] = {}  # of them, periods told to stop (no velocity kept every row)
        self.max_change_m_s = 0.0

    def apply(
        self, t_s: float, vehicles: dict[str, Vehicle], peers: dict[str, tuple[F64, F64]] | None = None
    ) -> None:
        """`peers`: (position, velocity) of aircraft other processes fly (gcs.flight.transit_peers),
        kept clear of as aircraft this process does not steer."""
        seen = [n for n, v in vehicles.items()
                if v.telemetry.pos_ned_m is not None and v.telemetry.vel_ned_m_s is not None]  # fmt: skip
        targets = {n: vehicles[n].transit_target_ned_m for n in seen}
        others = list((peers or {}).values())
        guarded = np.array([targets[n] is not None for n in seen] + [False] * len(others), dtype=bool)
        for v in vehicles.values():
            v.transit_velocity_ned_m_s = None
        if not guarded.any():
            self._end_spells(t_s, set())
            return
        pos = np.array([vehicles[n].telemetry.pos_ned_m for n in seen] + [p for p, _ in others])
        vel = np.array([vehicles[n].telemetry.vel_ned_m_s for n in seen] + [v for _, v in others])
        target = np.array([targets[n] if targets[n] is not None else (0.0, 0.0, 0.0) for n in seen]
                          + [(0.0, 0.0, 0.0)] * len(others))  # fmt: skip
        result = transit_velocities(self.params, pos, vel, target, guarded)
        changed = set()
        for i in np.flatnonzero(result.changed):
            name = seen[i]
            changed.add(name)
            velocity = result.vel_m_s[i]
            vehicles[name].transit_velocity_ned_m_s = tuple(float(x) for x in velocity)  # type: ignore[assignment]
            change = float(np.linalg.norm(velocity - result.nominal_m_s[i]))
            spell = self._spells.setdefault(name, _Spell(t_s))
            spell.periods += 1
            spell.max_change_m_s = max(spell.max_change_m_s, change)
            self.periods[name] = self.periods.get(name, 0) + 1
            self.max_change_m_s = max(self.max_change_m_s, change)
            if result.infeasible[i]:
                self.infeasible[name] = self.infeasible.get(name, 0) + 1
        self._end_spells(t_s, changed)

    def _end_spells(self, t_s: float, still: set[str]) -> None:
        for name in [n for n in self._spells if n not in still]:
            spell = self._spells.pop(name)
            self._flog.event(
                t_s, "transit_guard", name, "kept clear on its way to a point",
                since_s=spell.since_s, periods=spell.periods, max_change_m_s=spell.max_change_m_s,
            )  # fmt: skip

    def summary(self) -> dict[str, object]:
        return {"periods": dict(self.periods), "infeasible": dict(self.infeasible),
                "max_change_m_s": self.max_change_m_s}  # fmt: skip
