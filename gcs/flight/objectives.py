"""The flight summary (the same keys as `gcs simulate`) and the mission's objectives."""

from __future__ import annotations

from typing import Any

from gcs.analysis.metrics import summarize
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.runner import FlightResult
from gcs.mission.model import Mission


def flight_summary(
    mission: Mission, result: FlightResult, log_path: str | None, autopilot: str = "mock"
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
        separation_guard=result.separation_guard or {"on": False},
        closest_pair=result.closest_pair,
        closest_pair_truth=result.closest_pair_truth,
        geofence_breaches=result.geofence_breaches,
        battery_landed=result.battery_landed,
        preflight_failures=result.preflight_failures,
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
    # The guard's distance is the objective where it is measured to hold it: on the mock. On
    # PX4 SIH its estimates let pairs through (0.25-0.66 m measured, docs/safety.md): there the
    # autopilot's own [objectives.<autopilot>] bound applies, and the guard's is reported.
    held_everywhere = summary.get("autopilot", "mock") in ("mock", "ideal-mock")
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
    return out
