"""The flight's watch on its vehicle links: each one's quality once a period (`LinkQuality`),
a degraded or recovered link logged, shown and recorded as an event, and the figures in the
summary (`link`: per vehicle the worst quality over a window and the time spent degraded)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from gcs.mission.model import LinkConfig
from gcs.vehicle.config import Phase
from gcs.vehicle.driver import VehicleLink
from gcs.vehicle.link_quality import LinkQuality

log = logging.getLogger(__name__)
CHECK_PERIOD_S = 0.1


class LinkWatch:
    def __init__(self, links: Sequence[VehicleLink], config: LinkConfig, flight_log: Any) -> None:
        self._links = list(links)
        self._config = config
        self._flog = flight_log
        self._quality = {lk.vehicle.name: LinkQuality(config) for lk in self._links}
        self._next_s = float("-inf")

    def check(self, t_s: float) -> None:
        if t_s < self._next_s:
            return
        # A quality over seconds needs no 50 Hz look: ten a second keep it cheap at 200 aircraft.
        self._next_s = t_s + CHECK_PERIOD_S
        for link in self._links:
            name = link.vehicle.name
            if link.vehicle.phase.terminal or link.vehicle.phase is Phase.DISCOVER:
                continue  # not heard yet (the discovery watch's), or no longer flown
            counters = link.channel.counters()
            own = counters.of(link.vehicle.sysid or 0)
            change = self._quality[name].update(t_s, counters.frames_received, own.lost)
            if change is None:
                continue
            window = self._config.quality_window_s
            if change.degraded:
                text = f"link degraded: {change.quality:.0%} of its frames in the last {window:g} s"
                log.warning("vehicle %s: %s", name, text)
            else:
                text = f"link recovered: {change.quality:.0%} of its frames in the last {window:g} s"
                log.info("vehicle %s: %s", name, text)
            self._flog.event(t_s, "link", name, text, quality=round(change.quality, 4))

    def quality(self, name: str) -> float | None:
        """The link's latest quality (None: not measured yet)."""
        q = self._quality.get(name)
        return None if q is None else q.quality

    @property
    def degraded(self) -> list[str]:
        return [n for n, q in self._quality.items() if q.degraded]

    def summary(self) -> dict[str, dict[str, float | None]]:
        return {
            n: {"min_quality": q.min_quality, "degraded_s": round(q.degraded_s, 3)}
            for n, q in self._quality.items()
        }
