"""Discovery as the operator sees it: which aircraft, on which link, have not been heard from.

The vehicles give up by themselves (`VehicleConfig.discover_timeout_s`, on the flight's clock)
but do not know their links; this says, every few seconds, whom the flight is still waiting
for, and once, in one line, whom it never heard from.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

from gcs.vehicle.commands import VehicleUnseen
from gcs.vehicle.config import Phase
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)

FIRST_REPORT_S = 1.0  # a running vehicle answers within milliseconds; PX4 SIH's boot takes seconds
REPORT_EVERY_S = 5.0  # often enough to show the flight is waiting, rarely enough to stay readable


class DiscoveryWatch:
    """Fed each period (`check`) until every aircraft was heard from or given up on."""

    def __init__(
        self, links: Mapping[str, str], timeout_s: float | None, first_report_s: float = FIRST_REPORT_S,
        report_every_s: float = REPORT_EVERY_S,
    ) -> None:  # fmt: skip
        self._links = dict(links)  # aircraft name -> its MAVLink URL
        self._timeout_s = timeout_s
        self._first_s, self._every_s = first_report_s, report_every_s
        self._start_s: float | None = None
        self._next_report_s = 0.0
        self.finished = False

    def check(self, t_s: float, vehicles: Mapping[str, Vehicle]) -> None:
        """Say whom we still wait for when a report is due; once no one is, whom we never heard."""
        if self.finished:
            return
        if self._start_s is None:
            self._start_s, self._next_report_s = t_s, t_s + self._first_s
        waiting = [n for n, v in vehicles.items() if _not_heard(v) and v.phase is Phase.DISCOVER]
        if not waiting:
            self.report_unseen(vehicles)
        elif t_s >= self._next_report_s:
            # From now, not from when it was due: a stalled loop must not burst reports.
            self._next_report_s = t_s + self._every_s
            limit = "" if self._timeout_s is None else f", giving up at {self._timeout_s:g} s"
            log.info(
                "waiting for the first heartbeat of %d of %d aircraft (%.0f s%s): %s",
                len(waiting), len(vehicles), t_s - self._start_s, limit, self._named(waiting),
            )  # fmt: skip

    def report_unseen(self, vehicles: Mapping[str, Vehicle], waited_s: float | None = None) -> None:
        """Discovery is over: one line naming every aircraft never heard from, and its link.
        `waited_s`: how long they were waited for; None: as long as the vehicles say they were."""
        self.finished = True
        unseen = {n: v for n, v in vehicles.items() if v.phase is Phase.UNSEEN}
        if not unseen:
            return
        if waited_s is None:
            waits = (v.error.waited_s for v in unseen.values() if isinstance(v.error, VehicleUnseen))
            waited_s = max(waits, default=0.0)
        log.error(
            "never heard from %s in %.1f s: is each one running, and is that its URL?",
            self._named(list(unseen)), waited_s,
        )  # fmt: skip

    def _named(self, names: list[str]) -> str:
        return ", ".join(f"{n} ({self._links[n]})" if n in self._links else n for n in names)


def _not_heard(vehicle: Vehicle) -> bool:
    return vehicle.telemetry.last_heartbeat_s is None
