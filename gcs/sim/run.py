"""One ideal-model run from a mission to its summary, as `gcs simulate` reports it."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from gcs.analysis.metrics import SETTLE_THRESHOLDS_M, summarize
from gcs.control.hierarchy import build_hierarchy
from gcs.mission.model import Mission
from gcs.sim.ideal import Scenario, simulate_ideal


def run_ideal(
    mission: Mission, scenario: Scenario, progress: Callable[[float], None] | None = None
) -> dict[str, Any]:
    started = time.perf_counter()
    law, disturbance = scenario.law, scenario.disturbance
    trace = simulate_ideal(mission, scenario, progress)
    gains = mission.gains_for(law)
    summary = summarize(trace, build_hierarchy(mission), gains, mission.vehicle.drag_per_mass_1_s, law)
    summary["leader_mode"] = scenario.leader_mode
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
