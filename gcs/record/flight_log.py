"""What the flight tells its recorder: per period, per control tick, events and the outcome.

`FlightLog` runs on the loop and only hands plain values to the recorder (`submit`); the
builders below run in the recorder's writer process and turn them into JSON messages. So a
builder is a module-level function of its arguments. Without a recorder every method returns
at once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gcs.record import schemas
from gcs.record.channels import (
    TELEMETRY_FIELDS,
    pack_tick,
    plain,
    telemetry_messages,
    telemetry_values,
    tick_messages,
)
from gcs.record.events import StatusKey, changes, event, status_key, vehicle_status
from gcs.record.foxglove import FleetScene
from gcs.record.recorder import JsonMessage

if TYPE_CHECKING:  # not imported at run time: the writer process imports this module
    from gcs.control.hierarchy import Hierarchy
    from gcs.mission.model import Mission

_POS, _Q = TELEMETRY_FIELDS.index("pos_ned_m"), TELEMETRY_FIELDS.index("q_wxyz")
# A vehicle whose status changed this period: (name, previous key or None, key, error or None).
StatusChange = tuple[str, StatusKey | None, StatusKey, str | None]


class FlightLog:
    def __init__(
        self, recorder: Any, mission: Mission, hierarchy: Hierarchy, foxglove_every: int = 5
    ) -> None:
        self._rec = recorder
        self._scene = FleetScene(mission.exogenous.name, hierarchy)
        self._every = foxglove_every  # Foxglove channels at control rate / 5 (10 Hz at 50 Hz)
        self._periods = 0
        self._status: dict[str, StatusKey] = {}

    def period(self, t_s: float, vehicles: dict[str, Any]) -> None:
        """Once per control period, after the period's telemetry arrived; ends the last one's batch."""
        if self._rec is None:
            return
        self._rec.flush()
        rows, changed = [], []
        for name, v in vehicles.items():
            phase = v.phase.value
            rows.append((name, phase, telemetry_values(v.telemetry)))
            key = status_key(phase, v.telemetry)
            if key != (old := self._status.get(name)):  # a tuple compare: the events are built later
                self._status[name] = key
                changed.append((name, old, key, None if v.error is None else str(v.error)))
        scene = self._scene if self._periods % self._every == 0 else None
        self._rec.submit(period_messages, t_s, rows, changed, scene)
        self._periods += 1

    def tick(self, t_s: float, tau_s: float, tick: Any) -> None:
        if self._rec is not None:
            self._rec.submit(tick_messages, t_s, tau_s, pack_tick(tick))

    def event(self, t_s: float, kind: str, vehicle: str | None = None, detail: str = "", **data: Any) -> None:
        if self._rec is not None:
            self._rec.submit(event_messages, t_s, kind, vehicle, detail, data)


def record_outcome(recorder: Any, t_s: float, summary: dict[str, Any], failures: list[str]) -> None:
    """The flight summary (the numbers `gcs fly` printed) and one event per objective verdict."""
    recorder.submit(outcome_messages, t_s, summary, failures)


# --- builders: run in the writer process ------------------------------------------------------
def period_messages(
    t_s: float,
    rows: list[tuple[str, str, tuple[Any, ...]]],
    changed: list[StatusChange],
    scene: FleetScene | None,
) -> list[JsonMessage]:
    out: list[JsonMessage] = list(telemetry_messages(t_s, rows))
    for name, old, new, error in changed:
        out += changes(t_s, name, None if old is None else vehicle_status(old), vehicle_status(new, error))
    if scene is not None:
        poses = {
            name: (pos, q)
            for name, _, values in rows
            if (pos := values[_POS]) is not None and (q := values[_Q]) is not None
        }
        out += scene.messages(t_s, poses)
    return out


def event_messages(
    t_s: float, kind: str, vehicle: str | None, detail: str, data: dict[str, Any]
) -> list[JsonMessage]:
    return [event(t_s, kind, vehicle, detail, **data)]


def outcome_messages(t_s: float, summary: dict[str, Any], failures: list[str]) -> list[JsonMessage]:
    out = [("/flight/summary", "gcs.FlightSummary", schemas.FLIGHT_SUMMARY, t_s, plain(summary))]
    if failures:
        out += [event(t_s, "objective_failed", None, line) for line in failures]
    else:
        out.append(event(t_s, "objectives_met", None, "all objectives held"))
    return out
