"""The separation-guard stage of the formation tick (gcs.control.separation).

After the laws: every flying aircraft's nominal command is filtered against every other flying
aircraft within range, from the states the agents published on the bus this tick (each agent's
own, predicted when the prediction stage is on), so the same inputs give the same guarded
commands in the flight and in its replay. It counts what it did for the summary. Off
(`[safety] separation_guard = false` or `gcs fly --no-separation-guard`), the stage is absent
and the paper's law flies untouched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics
from gcs.control.geofence import Fence
from gcs.control.separation import GuardParams, GuardResult, guard_commands
from gcs.mission.model import SafetyConfig

F64 = NDArray[np.float64]


@dataclass
class GuardCounts:
    """What the guard did over a flight, for the summary."""

    ticks: int = 0  # ticks in which it changed at least one command
    per_aircraft: dict[str, int] = field(default_factory=dict)  # ticks each one was changed
    infeasible_ticks: int = 0  # ticks in which some pair needed more than the box allowed
    max_delta_m_s2: float = 0.0
    min_barrier_m_s: float = float("inf")

    def as_summary(self, config: SafetyConfig, separation: bool, fence: bool) -> dict[str, object]:
        return {
            "on": separation,  # the pairs' rows; with the fence's only, the counts are the fence's
            "fence": fence,
            "min_separation_m": config.min_separation_m,
            "barrier_m": config.barrier_m,
            "intervention_ticks": self.ticks,
            "interventions": dict(self.per_aircraft),
            "infeasible_ticks": self.infeasible_ticks,
            "max_delta_m_s2": self.max_delta_m_s2,
        }


class SeparationGuard:
    def __init__(
        self, config: SafetyConfig, drag_1_s: float, u_max_m_s2: float, fence: Fence | None = None,
        separation: bool = True,
    ) -> None:  # fmt: skip
        """`fence`: its rows join each aircraft's QP (predicted breaches bent inward);
        `separation` False: the fence's rows only."""
        self.config = config
        self.params = GuardParams(
            barrier_m=config.barrier_m, brake_m_s2=config.brake_m_s2, gamma_1_s=config.gamma_1_s,
            range_m=config.range_m, drag_1_s=drag_1_s, u_max_m_s2=u_max_m_s2, separation=separation,
            fence=fence,
        )  # fmt: skip
        self.counts = GuardCounts()

    def apply(
        self, own: dict[str, Kinematics], u_nom: dict[str, F64], peers: dict[str, Kinematics] | None = None
    ) -> dict[str, F64]:
        """Δu per aircraft of `u_nom` (zero where untouched); u_nom + Δu is what flies. `peers`:
        aircraft flown by other processes (their states from the bus), kept clear of, not guarded."""
        if not u_nom:
            return {}
        result = guard_tick(self.params, own, u_nom, peers)
        self._count(list(u_nom), result)
        return {n: result.delta_m_s2[i] for i, n in enumerate(u_nom)}

    def _count(self, names: list[str], result: GuardResult) -> None:
        c = self.counts
        c.min_barrier_m_s = min(c.min_barrier_m_s, result.min_h_m_s)
        if not result.guarded.any():
            return
        c.ticks += 1
        c.infeasible_ticks += bool(result.infeasible.any())
        for i in np.flatnonzero(result.guarded):
            c.per_aircraft[names[i]] = c.per_aircraft.get(names[i], 0) + 1
        c.max_delta_m_s2 = max(c.max_delta_m_s2, float(np.linalg.norm(result.delta_m_s2, axis=1).max()))


def guard_tick(
    params: GuardParams, own: dict[str, Kinematics], u_nom: dict[str, F64],
    peers: dict[str, Kinematics] | None = None,
) -> GuardResult:  # fmt: skip
    """The guarded commands of the aircraft of `u_nom` (rows in its order), each against all the
    others and the `peers` (the flight and `gcs replay` both compute through here); the result
    has the rows of `u_nom` only."""
    names = list(u_nom)
    kin = [own[n] for n in names] + list((peers or {}).values())
    pos = np.stack([k.pos_m for k in kin])
    vel = np.stack([k.vel_m_s for k in kin])
    u = np.stack([u_nom[n] for n in names])
    if len(kin) == len(names):
        return guard_commands(pos, vel, u, params)
    u = np.concatenate([u, np.zeros((len(kin) - len(names), 3))])
    r = guard_commands(pos, vel, u, params, solved=len(names))
    n = len(names)
    return GuardResult(r.u_m_s2[:n], r.delta_m_s2[:n], r.guarded[:n], r.infeasible[:n], r.min_h_m_s)
