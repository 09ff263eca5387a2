"""Keeps simulated time at `speed` times wall time (realtime: speed 1)."""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable

log = logging.getLogger(__name__)
WallClock = Callable[[], float]  # monotonic seconds
Sleep = Callable[[float], Awaitable[None]]
MAX_LAG_S = 0.25  # further behind than this and we stop trying to catch up


class Pacer:
    def __init__(self, speed: float, wall_clock: WallClock = time.monotonic, sleep: Sleep = asyncio.sleep):
        self.speed = speed
        self._wall = wall_clock
        self._sleep = sleep
        self._base_wall_s = wall_clock()
        self._base_sim_us = 0
        self.lag_events = 0

    def rebase(self, sim_us: int) -> None:
        """Start pacing afresh from now (after lockstep has been driving the clock)."""
        self._base_wall_s, self._base_sim_us = self._wall(), sim_us

    async def wait_until(self, sim_us: int) -> None:
        target = self._base_wall_s + (sim_us - self._base_sim_us) / 1e6 / self.speed
        delay = target - self._wall()
        if delay < -MAX_LAG_S:
            self.lag_events += 1
            log.debug("behind wall clock by %.3f s; rebasing", -delay)
            self.rebase(sim_us)
        await self._sleep(max(delay, 0.0))
