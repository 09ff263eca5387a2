"""One ideal-model run from a mission to its summary, as `gcs simulate` reports it."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from gcs.analysis.metrics import SETTLE_THRESHOLDS_M, summarize
from gcs.control.hierarchy import build_hierarchy
from gcs.mission.model import LeaderLaw, Mission
from gcs.sim.ideal import LeaderMode, simulate_ideal


def run_ideal(
    mission: Mission,
    law: LeaderLaw,
    leader_mode: LeaderMode = "reference",
    disturbance: bool | None = None,
    duration_s: float | None = None,
    dt_s: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    started = time.perf_counter()
    trace = simulate_ideal(mission, law, leader_mode, disturbance, duration_s, dt_s, progress)
    gains = mission.gains_for(law)
    summary = summarize(trace, build_hierarchy(mission), gains, mission.vehicle.drag_per_mass_1_s, law)
    summary["leader_mode"] = leader_mode
    summary["disturbance"] = mission.disturbance.enabled if disturbance is None else disturbance
    summary["wall_time_s"] = time.perf_counter() - started
    return summary


def settle_ratios(finite_time: dict[str, Any], pd: dict[str, Any]) -> dict[str, float | None]:
    """FT/PD settle-time ratio per threshold (None where either never settled)."""
    ratios: dict[str, float | None] = {}
    for h in map(str, SETTLE_THRESHOLDS_M):
        ft, base = finite_time["settle_time_s"][h], pd["settle_time_s"][h]
        ratios[h] = ft / base if ft is not None and base else None
    return ratios
