"""The flight summary (the same keys as `gcs simulate`) and the mission's objectives."""

from __future__ import annotations

import math
from typing import Any

from gcs.analysis.metrics import summarize
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.runner import FlightResult
from gcs.mission.model import Mission

MEASURED = ("steady_formation_error_m", "follower_velocity_error_m_s", "min_separation_m")


def flight_summary(
    mission: Mission, result: FlightResult, log_path: str | None, autopilot: str = "mock",
    positioning: str = "gps",
) -> dict[str, Any]:
    gains = mission.gains_for(result.law)
    if result.trace is not None:
        summary = summarize(
            result.trace, build_hierarchy(mission), gains, mission.vehicle.drag_per_mass_1_s, result.law,
            (mission.objectives_for(autopilot).settle_threshold_m,),
        )  # fmt: skip
    else:
        summary = {"law": result.law, "settle_time_s": {}, "sim_time_s": 0.0}
    summary.update(
        wall_time_s=result.wall_time_s,
        real_time_factor=result.sim_time_s / result.wall_time_s if result.wall_time_s else None,
        flight_sim_time_s=result.sim_time_s,
        messages=result.messages,
        link=result.link,
        log=log_path,
        phases=result.phases,
        errors=result.errors,
        saturated_follower_ticks=result.saturated_ticks,
        limited_setpoint_ticks=result.limited_ticks,
        autopilot=autopilot,
        positioning=positioning,
        separation_guard=result.separation_guard or {"on": False},
        closest_pair=result.closest_pair,
        closest_pair_truth=result.closest_pair_truth,
        geofence_breaches=result.geofence_breaches,
        battery_landed=result.battery_landed,
        stale_telemetry=result.stale_telemetry,
        transit_guard=result.transit_guard,
        preflight_failures=result.preflight_failures,
        signing={"on": True, "received": result.signing} if result.signing else {"on": False},
        lockstep_timeouts=result.lockstep_timeouts,
        autopilot_clock_rate=result.autopilot_clock_rate,
    )
    return summary


def failed_objectives(mission: Mission, summary: dict[str, Any]) -> list[str]:
    """One line per objective that did not hold (empty: the mission succeeded), against the
    objectives of the autopilot that flew (the mission's, or its [objectives.<autopilot>])."""
    o = mission.objectives_for(summary.get("autopilot", "mock"))
    out = []
    if summary.get("interrupted"):
        out.append("flight interrupted (Ctrl-C or SIGTERM): the fleet was landed early")
    out += summary.get("preflight_failures") or []
    unseen = [n for n, p in summary["phases"].items() if p == "unseen"]
    if unseen:  # one line for all: each one's error would say the same
        out.append(f"never heard from (no heartbeat, nothing flown): {', '.join(unseen)}")
    for name, error in summary["errors"].items():
        if name not in unseen:
            out.append(f"{name}: {error}")
    lost = [n for n, p in summary["phases"].items() if p == "lost"]
    if lost:
        out.append(f"vehicle(s) lost: {', '.join(lost)}")
    not_done = [n for n, p in summary["phases"].items() if p not in ("done", "lost", "unseen")]
    if not_done:
        out.append(f"not landed and disarmed: {', '.join(not_done)}")
    if "steady_formation_error_m" not in summary:
        out.append("the mission never started")
        return out
    unmeasured = [k for k in MEASURED if not math.isfinite(summary.get(k, math.nan))]
    if unmeasured:  # NaN compares false with every bound: it would pass them all
        out.append(f"not measured (no complete formation sample): {', '.join(unmeasured)}")
    settle = summary["settle_time_s"].get(str(o.settle_threshold_m))
    if settle is None or settle > o.settle_within_s:
        out.append(f"formation did not settle to {o.settle_threshold_m} m within {o.settle_within_s} s")
    if summary["steady_formation_error_m"] > o.steady_error_max_m:
        out.append(
            f"steady formation error {summary['steady_formation_error_m']:.3g} m > {o.steady_error_max_m} m"
        )
    if summary["follower_velocity_error_m_s"] > o.follower_velocity_error_max_m_s:
        out.append(
            f"follower velocity error {summary['follower_velocity_error_m_s']:.3g} m/s > "
            f"{o.follower_velocity_error_max_m_s} m/s"
        )
    # With the guard on, the separation it keeps is the objective.
    guard = summary.get("separation_guard") or {}
    # The guard's distance is the objective where the estimates it acts on are good enough for
    # it: on the mock, and on PX4 SIH positioned by mocap. On PX4 SIH's own GPS and baro the
    # estimates are off the truth by up to 0.5 m across and 1 m in height (docs/safety.md): there
    # the autopilot's own [objectives.<autopilot>] bound applies, and the guard's is reported.
    autopilot = summary.get("autopilot", "mock")
    held_everywhere = autopilot in ("mock", "ideal-mock") or summary.get("positioning") == "mocap"
    required = guard["min_separation_m"] if guard.get("on") and held_everywhere else o.min_separation_m
    if summary["min_separation_m"] < required:
        out.append(f"minimum separation {summary['min_separation_m']:.3g} m < {required} m")
    for name in summary.get("geofence_breaches") or {}:
        out.append(f"{name} crossed the geofence")
    closest = summary.get("closest_pair")
    # take-off and landing too, on the mock
    if guard.get("on") and held_everywhere and closest is not None and closest["distance_m"] < required:
        a, b = closest["pair"]
        out.append(
            f"{a} and {b} came {closest['distance_m']:.3g} m apart ({closest['phases'][0]}, "
            f"t = {closest['t_s']:.1f} s) < {required} m"
        )
    truth = summary.get("closest_pair_truth")  # where the simulator says where they really were
    if guard.get("on") and held_everywhere and truth is not None and truth["distance_m"] < required:
        a, b = truth["pair"]
        out.append(
            f"{a} and {b} came {truth['distance_m']:.3g} m apart in truth ({truth['phases'][0]}, "
            f"t = {truth['t_s']:.1f} s) < {required} m"
        )
    return out
