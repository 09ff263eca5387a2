"""The summary of a distributed flight, with the keys of `gcs fly`'s, from its agents' parts.

The formation's figures are computed as `gcs report` computes them from a recording, over the
agents' recordings interleaved in time (what the merged file holds); the closest pair over the
whole flight from every vehicle's recorded telemetry, period by period (each agent saw only its
own); each aircraft's phase, error, message counts, link, guard, fence and battery figures from
its agent's own summary. An agent that left no summary (killed) is named with its exit code.
"""

from __future__ import annotations

import heapq
import json
import logging
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from gcs.flight.separation_watch import closest_airborne_pair
from gcs.flight.supervisor import SupervisorRun
from gcs.mavlink import ids
from gcs.mission.model import Mission
from gcs.record.reader import RecordedMessage, RecordingTruncated, read_messages
from gcs.replay.recorded import open_recording
from gcs.report.flight_data import flight_data_of

log = logging.getLogger(__name__)


def interleaved(parts: Iterable[Path]) -> Iterator[RecordedMessage]:
    """Every part's messages in log-time order (ties: part order), each part up to any cut."""
    return heapq.merge(*(_tolerant(p) for p in parts), key=lambda m: m.log_time_ns)


def _tolerant(path: Path) -> Iterator[RecordedMessage]:
    try:
        yield from read_messages(path, strict=True)
    except RecordingTruncated as exc:
        log.warning("%s", exc)


def fleet_summary(
    mission: Mission, parts: dict[str, Path], summaries: dict[str, Path], run: SupervisorRun, autopilot: str,
    positioning: str = "gps",
) -> dict[str, Any]:  # fmt: skip
    """`positioning`: PX4 SIH's, as the supervisor's fleet was started (mocap: the field's
    motion capture, fed from the supervisor's process; it decides the separation objective)."""
    if not parts:
        return _nothing_recorded(mission, run, autopilot)
    files = list(dict.fromkeys(parts.values()))  # a group agent's part holds several aircraft
    first = files[0]
    data = flight_data_of(open_recording(first), interleaved(files), first)
    summary = data.summary
    read = {p: json.loads(p.read_text()) for p in dict.fromkeys(summaries.values()) if p.exists()}
    own = {n: read[p] for n, p in summaries.items() if p in read}  # by aircraft
    agents = list(read.values())  # by agent process: what it counted once for all it flew
    exits = {a.name: a.exit_code for a in run.agents}
    summary["phases"] = {n: own[n]["phases"].get(n, "?") if n in own else summary["phases"].get(n, "unseen")
                         for n in mission.agent_names}  # fmt: skip
    errors = {n: s["errors"][n] for n, s in own.items() if n in s.get("errors", {})}
    errors |= {n: f"its agent ended with exit code {exits.get(n)} and left no summary"
               for n in mission.agent_names if n not in own}  # fmt: skip
    summary["errors"] = errors
    summary["messages"] = {n: s["messages"].get(n, {}) for n, s in own.items()}
    summary["link"] = {n: s.get("link", {}).get(n) for n, s in own.items()}
    rates = {n: s.get("autopilot_clock_rate") or {} for n, s in own.items()}
    summary["autopilot_clock_rate"] = {n: r.get(n) for n, r in rates.items()}
    summary["separation_guard"] = _guards([s.get("separation_guard") for s in agents])
    summary["geofence_breaches"] = _union(s.get("geofence_breaches") for s in agents)
    summary["battery_landed"] = _union(s.get("battery_landed") for s in agents)
    summary["stale_telemetry"] = _union(s.get("stale_telemetry") for s in agents)
    summary["transit_guard"] = _transits([s.get("transit_guard") for s in agents])
    summary["preflight_failures"] = [f for s in agents for f in s.get("preflight_failures") or []]
    signed = {
        n: c
        for s in agents
        if (s.get("signing") or {}).get("on")
        for n, c in s["signing"]["received"].items()
    }
    summary["signing"] = {"on": True, "received": signed} if signed else {"on": False}
    summary["closest_pair"] = closest_pair_of(interleaved(files), 1.0 / mission.control_rate_hz)
    summary["autopilot"] = autopilot
    summary["positioning"] = positioning
    summary["wall_time_s"] = run.wall_time_s
    summary["lockstep_timeouts"] = run.lockstep_timeouts
    sim = summary.get("flight_sim_time_s") or 0.0
    summary["real_time_factor"] = sim / run.wall_time_s if run.wall_time_s else None
    timing = fleet_timing({s.get("aircraft", "?"): s["timing"] for s in agents if "timing" in s})
    if timing is not None:
        summary["timing"] = timing
    summary["distributed"] = {
        "agents": {a.name: {"pid": a.pid, "exit_code": a.exit_code} for a in run.agents},
        "orders": [{"order": o, "acknowledged": sorted(acks)} for _, o, acks in run.orders],
        "events": list(run.events),
    }
    return summary


def fleet_timing(agents: dict[str, dict[str, Any]]) -> dict[str, Any] | None:
    """The agents' `--timing` reports as one (gcs.flight.timing): each agent runs its own loop,
    so the fleet's rate is the lowest agent's, its p99 latency the worst agent's (a bound on the
    p99 of all setpoints together), its missed deadlines and periods everyone's; CPU per period
    is the median agent's (each process flies one aircraft); every agent's own report is kept."""
    if not agents:
        return None
    reports = list(agents.values())

    def worst(key: str) -> float | None:
        values = [r[key] for r in reports if r.get(key) is not None]
        return max(values) if values else None

    cpu = [r["cpu_ms_per_period"] for r in reports if r.get("cpu_ms_per_period") is not None]
    return {
        "rate_hz": min(r["rate_hz"] for r in reports),
        "rate_hz_median": float(np.median([r["rate_hz"] for r in reports])),
        "periods": sum(r["periods"] for r in reports),
        "missed_deadlines": sum(r["missed_deadlines"] for r in reports),
        "setpoints": sum(r["setpoints"] for r in reports),
        "latency_median_ms": float(np.median([r["latency_median_ms"] for r in reports
                                              if r.get("latency_median_ms") is not None] or [np.nan])),
        "latency_p99_ms": worst("latency_p99_ms"),
        "latency_max_ms": worst("latency_max_ms"),
        "cpu_ms_per_period": float(np.median(cpu)) if cpu else None,
        "cpu_ms_per_period_total": float(sum(cpu)) if cpu else None,
        "agents": agents,
    }  # fmt: skip


def closest_pair_of(messages: Iterable[RecordedMessage], period_s: float) -> dict[str, object] | None:
    """The closest two vehicles over the recorded periods, at least one off the ground, as
    `gcs.flight.separation_watch` measures it in one process."""
    best: dict[str, object] | None = None
    period: dict[str, dict[str, Any]] = {}
    t_now: int | None = None
    period_ns = int(period_s * 1e9)

    def judge() -> None:
        nonlocal best
        names = [n for n, v in period.items() if v["pos_ned_m"] is not None and v["phase"] not in TERMINAL]
        if len(names) < 2:
            return
        pos = np.array([period[n]["pos_ned_m"] for n in names], dtype=float)
        up = np.array([period[n]["landed_state"] != ids.MAV_LANDED_STATE_ON_GROUND for n in names])
        found = closest_airborne_pair(names, pos, up)
        if found is not None and (best is None or found[0] < best["distance_m"]):  # type: ignore[operator]
            d, (a, b) = found
            best = {"distance_m": d, "pair": [a, b], "t_s": t_now / 1e9 if t_now else 0.0,
                    "phases": [period[a]["phase"], period[b]["phase"]]}  # fmt: skip

    for m in messages:
        if not m.topic.endswith("/telemetry") or not m.topic.startswith("/vehicle/"):
            continue
        name = m.topic.split("/")[2]
        # one period: every vehicle's telemetry of the same instant (lockstep), or within one
        # period of the first (agents on the wall clock each at their own instant)
        if t_now is None or name in period or m.log_time_ns - t_now >= period_ns:
            judge()
            period, t_now = {}, m.log_time_ns
        period[name] = json.loads(m.data)
    judge()
    return best


TERMINAL = ("done", "lost", "failed", "unseen")


def _guards(parts: list[dict[str, Any] | None]) -> dict[str, Any]:
    on = [p for p in parts if p]
    if not on:
        return {"on": False}
    out = dict(on[0])
    out["interventions"] = {k: v for p in on for k, v in (p.get("interventions") or {}).items()}
    out["intervention_ticks"] = sum(p.get("intervention_ticks", 0) for p in on)  # each agent's own
    out["infeasible_ticks"] = sum(p.get("infeasible_ticks", 0) for p in on)
    out["max_delta_m_s2"] = max(p.get("max_delta_m_s2", 0.0) for p in on)
    return out


def _union(parts: Iterable[dict[str, Any] | None]) -> dict[str, Any] | None:
    seen = [p for p in parts if p is not None]
    return None if not seen else {k: v for p in seen for k, v in p.items()}


def _transits(parts: list[dict[str, Any] | None]) -> dict[str, Any] | None:
    """Each agent process's transit guard counts (gcs.flight.transit_stage), joined."""
    seen = [p for p in parts if p is not None]
    if not seen:
        return None
    return {
        "periods": _union(p["periods"] for p in seen) or {},
        "infeasible": _union(p["infeasible"] for p in seen) or {},
        "max_change_m_s": max(p["max_change_m_s"] for p in seen),
    }


def _nothing_recorded(mission: Mission, run: SupervisorRun, autopilot: str) -> dict[str, Any]:
    return {
        "law": mission.leader_law, "settle_time_s": {}, "sim_time_s": 0.0, "autopilot": autopilot,
        "phases": dict.fromkeys(mission.agent_names, "unseen"), "messages": {}, "link": {},
        "errors": {n: "its agent left no recording" for n in mission.agent_names},
        "separation_guard": {"on": False}, "preflight_failures": [], "wall_time_s": run.wall_time_s,
        "real_time_factor": None, "events": list(run.events),
    }  # fmt: skip
