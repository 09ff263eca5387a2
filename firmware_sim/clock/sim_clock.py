"""The fleet's simulated clock: one shared, read-only-to-others holder of simulated time."""

from __future__ import annotations


class SimClock:
    """Simulated time in integer microseconds (exact, so runs are reproducible); the fleet's
    loop is its only writer."""

    def __init__(self) -> None:
        self.now_us = 0

    @property
    def now_s(self) -> float:
        return self.now_us / 1e6
