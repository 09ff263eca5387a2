"""Injected time: everything in gcs that stamps or times out reads one of these.

In lockstep the simulator's time is the truth, so the flight's period driver advances a
`SimClock` to each period's end; in real time the same code reads the monotonic wall clock.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_s(self) -> float:
        """Seconds on this clock's own time line (only differences are meaningful)."""
        ...


class WallClock:
    """Monotonic wall time: immune to NTP steps, which would otherwise fire timeouts."""

    def now_s(self) -> float:
        return time.monotonic()


class SimClock:
    """Simulated time, moved only by `advance_to`; it never runs backwards."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._now_s = float(start_s)

    def now_s(self) -> float:
        return self._now_s

    def advance_to(self, t_s: float) -> None:
        if t_s < self._now_s:
            raise ValueError(f"SimClock cannot go back from {self._now_s} s to {t_s} s")
        self._now_s = float(t_s)
