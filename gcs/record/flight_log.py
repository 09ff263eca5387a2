"""What the flight tells its recorder: per period, per control tick, events and the outcome.

Every method only hands immutable values to the recorder's writer thread (`submit`); the JSON
is built there. Without a recorder every method returns at once.
"""

from __future__ import annotations

from typing import Any

from gcs.control.hierarchy import Hierarchy
from gcs.mission.model import Mission
from gcs.record import schemas
from gcs.record.channels import plain, telemetry_messages, tick_messages
from gcs.record.events import VehicleStatus, changes, event, status_of
from gcs.record.foxglove import FleetScene
from gcs.record.recorder import JsonMessage


class FlightLog:
    def __init__(
        self, recorder: Any, mission: Mission, hierarchy: Hierarchy, foxglove_every: int = 5
    ) -> None:
        self._rec = recorder
        self._scene = FleetScene(mission.exogenous.name, hierarchy)
        self._every = foxglove_every  # Foxglove channels at control rate / 5 (10 Hz at 50 Hz)
        self._periods = 0
        self._status: dict[str, VehicleStatus] = {}  # touched on the writer thread only

    def period(self, t_s: float, vehicles: dict[str, Any]) -> None:
        """Once per control period, after the period's telemetry arrived."""
        if self._rec is None:
            return
        snapshot = [(n, v.phase.value, v.telemetry, status_of(v)) for n, v in vehicles.items()]
        self._rec.submit(self._period_messages, t_s, snapshot, self._periods % self._every == 0)
        self._periods += 1

    def tick(self, t_s: float, tau_s: float, tick: Any) -> None:
        if self._rec is not None:
            self._rec.submit(tick_messages, t_s, tau_s, tick)

    def event(self, t_s: float, kind: str, vehicle: str | None = None, detail: str = "", **data: Any) -> None:
        if self._rec is not None:
            self._rec.submit(lambda: [event(t_s, kind, vehicle, detail, **data)])

    def _period_messages(self, t_s: float, snapshot: list[tuple[str, str, Any, VehicleStatus]], scene: bool):
        out: list[JsonMessage] = list(telemetry_messages(t_s, [(n, p, tel) for n, p, tel, _ in snapshot]))
        for name, _, _, status in snapshot:
            out += changes(t_s, name, self._status.get(name), status)
            self._status[name] = status
        if scene:
            poses = {
                n: (tel.pos_ned_m, tel.q_wxyz)
                for n, _, tel, _ in snapshot
                if tel.pos_ned_m is not None and tel.q_wxyz is not None
            }
            out += self._scene.messages(t_s, poses)
        return out


def record_outcome(recorder: Any, t_s: float, summary: dict[str, Any], failures: list[str]) -> None:
    """The flight summary (the numbers `gcs fly` printed) and one event per objective verdict."""

    def build() -> list[JsonMessage]:
        out = [("/flight/summary", "gcs.FlightSummary", schemas.FLIGHT_SUMMARY, t_s, plain(summary))]
        if failures:
            out += [event(t_s, "objective_failed", None, line) for line in failures]
        else:
            out.append(event(t_s, "objectives_met", None, "all objectives held"))
        return out

    recorder.submit(build)
