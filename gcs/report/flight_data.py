"""A recorded flight as the report needs it: its trace, its summary, its counters, one pass."""

from __future__ import annotations

import json
import logging
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs.analysis.trace import Trace
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.objectives import flight_summary
from gcs.flight.runner import FlightResult
from gcs.flight.trace_builder import TraceBuilder
from gcs.record.reader import RecordedMessage, RecordingTruncated, read_messages
from gcs.replay.recorded import RecordedFlight, ReplayError, open_recording
from gcs.replay.ticks import RecordedTick, ticks_of

log = logging.getLogger(__name__)
JUDGED_COUNTS = ("lost", "reordered", "duplicated", "stale", "bad")  # per vehicle, from the recorded summary


@dataclass(frozen=True)
class FlightData:
    flight: RecordedFlight
    trace: Trace
    summary: dict[str, Any]  # the keys of `gcs fly`'s summary, computed from the recording
    events: tuple[dict[str, Any], ...]
    truncated: str | None


class _Side:
    """What the report reads besides the ticks, gathered as the messages stream past."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.phases: dict[str, str] = {}
        self.events: list[dict[str, Any]] = []
        self.recorded_summary: dict[str, Any] = {}
        self.saturated = self.limited = 0
        self.first_t_s: float | None = None
        self.last_t_s = 0.0

    def watch(self, messages: Iterable[RecordedMessage]) -> Iterator[RecordedMessage]:
        for m in messages:
            self.counts[m.topic] += 1
            t_s = m.log_time_ns / 1e9
            self.first_t_s = t_s if self.first_t_s is None else min(self.first_t_s, t_s)
            self.last_t_s = max(self.last_t_s, t_s)
            if m.topic.endswith("/telemetry"):
                self.phases[m.topic.split("/")[2]] = json.loads(m.data)["phase"]
            elif m.topic == "/events":
                self.events.append(json.loads(m.data))
            elif m.topic == "/flight/summary":
                self.recorded_summary = json.loads(m.data)
            elif m.topic.endswith("/control"):
                self.saturated += b'"saturated":true' in m.data
            elif m.topic.endswith("/setpoint"):
                self.limited += b'"limited":true' in m.data
            yield m

    def messages(self) -> dict[str, dict[str, int]]:
        # Frames sent and received are counted from the raw channels; what the link and the
        # telemetry judged of them (lost, late, repeated, stale) only the recorded summary says.
        recorded = self.recorded_summary.get("messages", {})
        return {
            name: {"sent": self.counts[f"/mavlink/{name}/tx"], "received": self.counts[f"/mavlink/{name}/rx"],
                   **{k: recorded.get(name, {}).get(k, 0) for k in JUDGED_COUNTS}}
            for name in self.phases
        }  # fmt: skip


def one_per_period(ticks: Iterable[RecordedTick], period_s: float) -> Iterator[RecordedTick]:
    """The fleet's ticks, one per control period: agent processes of their own running on the
    wall clock (`gcs fly --distributed --clock realtime`) tick each at its own instant, so the
    ticks of different agents within one period make one (stamped with the first's time); ticks
    that already hold everyone (one process, lockstep) pass as they are."""
    group: list[RecordedTick] = []
    for tick in ticks:
        names = {a.name for g in group for a in g.agents}
        joins = group and tick.t_s - group[0].t_s < period_s and not names & {a.name for a in tick.agents}
        if group and not joins:
            yield _joined(group)
            group = []
        group.append(tick)
    if group:
        yield _joined(group)


def _joined(group: list[RecordedTick]) -> RecordedTick:
    if len(group) == 1:
        return group[0]
    first = group[0]
    batches = tuple(size for g in group for size in (g.batches or (len(g.agents),)))
    return RecordedTick(first.t_s, first.tau_s, tuple(a for g in group for a in g.agents), batches)


def load_flight(path: Path) -> FlightData:
    return flight_data_of(open_recording(path), read_messages(path, strict=True), path)


def flight_data_of(flight: RecordedFlight, messages: Iterable[RecordedMessage], path: Path) -> FlightData:
    """`load_flight` of a recording's messages (e.g. several agents' recordings interleaved)."""
    mission = flight.mission
    builder = TraceBuilder(mission.exogenous.name, build_hierarchy(mission))
    side = _Side()
    truncated = None
    start = None
    try:
        for tick in one_per_period(ticks_of(side.watch(messages)), 1.0 / mission.control_rate_hz):
            start = tick.t_s - tick.tau_s
            builder.add(tick.tau_s, tick.as_tick_result())
    except RecordingTruncated as exc:
        truncated = str(exc)
        log.warning("%s; the report covers what was read", exc)
    if len(builder) < 2:
        raise ReplayError(f"{path}: fewer than two complete control ticks recorded; nothing to report")
    failed = ("vehicle_lost", "vehicle_failed", "vehicle_unseen")
    errors = {e["vehicle"]: e["detail"] for e in side.events if e["kind"] in failed}
    result = FlightResult(
        law=flight.law, phases=side.phases, errors=errors, trace=builder.build(), mission_start_s=start,
        sim_time_s=side.last_t_s - (side.first_t_s or 0.0),
        wall_time_s=side.recorded_summary.get("wall_time_s") or 0.0,
        messages=side.messages(), saturated_ticks=side.saturated, limited_ticks=side.limited,
    )  # fmt: skip
    meta = flight.metadata
    autopilot, positioning = meta.get("autopilot", "mock"), meta.get("positioning", "gps")
    summary = flight_summary(mission, result, str(path), autopilot, positioning)
    return FlightData(flight, result.trace, summary, tuple(side.events), truncated)
