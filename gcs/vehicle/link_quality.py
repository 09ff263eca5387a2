"""A vehicle link's quality: the fraction of its frames that arrived over the last seconds.

Fed the link's running totals (frames received, frames the sequence numbers show lost) once a
period; quality is Δreceived / (Δreceived + Δlost) over `window_s`. Below `degraded_below` the
link is DEGRADED until quality is back above the threshold by `hysteresis`, so a link hovering
at the threshold does not flap. A silent link shows no loss until a frame arrives again (gaps are
seen from sequence numbers), so quality 0 is "nothing arrived", and silence is the lost rule's.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from gcs.mission.model import LinkConfig


@dataclass(frozen=True)
class QualityChange:
    degraded: bool
    quality: float  # over the window, 0 to 1


class LinkQuality:
    def __init__(self, config: LinkConfig, hysteresis: float = 0.05) -> None:
        self._config = config
        self._hysteresis = hysteresis
        self._totals: deque[tuple[float, int, int]] = deque()  # (t_s, received, lost)
        self.degraded = False
        self.quality: float | None = None  # None until a whole window has been seen
        self.min_quality: float | None = None
        self.degraded_s = 0.0
        self._last_t_s: float | None = None

    def update(self, t_s: float, received: int, lost: int) -> QualityChange | None:
        """This period's totals; the change of state, if there is one."""
        if self.degraded and self._last_t_s is not None:
            self.degraded_s += t_s - self._last_t_s
        self._last_t_s = t_s
        self._totals.append((t_s, received, lost))
        while len(self._totals) > 1 and self._totals[1][0] <= t_s - self._config.quality_window_s:
            self._totals.popleft()
        t0, received0, lost0 = self._totals[0]
        if t_s - t0 < self._config.quality_window_s * 0.99:
            return None  # not a whole window yet: no verdict
        got, missed = received - received0, lost - lost0
        self.quality = got / (got + missed) if got + missed else 0.0
        self.min_quality = self.quality if self.min_quality is None else min(self.min_quality, self.quality)
        threshold = self._config.degraded_below
        if not self.degraded and self.quality < threshold:
            self.degraded = True
            return QualityChange(True, self.quality)
        if self.degraded and self.quality >= threshold + self._hysteresis:
            self.degraded = False
            return QualityChange(False, self.quality)
        return None
