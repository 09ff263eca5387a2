"""The fleet side of docs/lockstep.md: wait set, responses, wall-clock timeout."""

from __future__ import annotations

import asyncio
import contextlib
import logging

log = logging.getLogger(__name__)
MISSES_BEFORE_LEAVING = 3


class LockstepCoordinator:
    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self.wait_set: set[int] = set()
        self._misses: dict[int, int] = {}
        self._answered: set[int] = set()
        self._pending_ns: int | None = None
        self._event = asyncio.Event()
        self.timeouts = 0

    @property
    def answered(self) -> frozenset[int]:
        """The vehicles whose clients answered the pending request."""
        return frozenset(self._answered)

    def begin_period(self, period_end_ns: int) -> None:
        self._pending_ns = period_end_ns
        self._answered = set()
        self._event.clear()

    def on_response(self, vehicle: int, ts1_ns: int) -> None:
        if self._pending_ns is None or ts1_ns > self._pending_ns:
            return  # not one of our requests
        if vehicle not in self.wait_set:
            log.info("lockstep: vehicle index %d joins the wait set", vehicle)
            self.wait_set.add(vehicle)
        if ts1_ns == self._pending_ns:
            self._misses[vehicle] = 0
            self._answered.add(vehicle)
            if self.wait_set <= self._answered:
                self._event.set()

    def leave(self, vehicle: int) -> None:
        self.wait_set.discard(vehicle)
        if self._pending_ns is not None and self.wait_set <= self._answered:
            self._event.set()  # the others have all answered: no need to wait for it

    async def gather(self, vehicles: set[int], timeout_s: float) -> bool:
        """Wait up to timeout_s of wall time for every one of `vehicles` to answer the pending
        request; False if some have not."""
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout_s
        while not vehicles <= self._answered:
            left = end - loop.time()
            if left <= 0:
                return False
            self._event.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._event.wait(), left)
        return True

    async def wait(self) -> bool:
        """Wait for every member's answer; False if nobody is in the wait set (then pace)."""
        if not self.wait_set:
            return False
        if self.wait_set <= self._answered:
            return True
        try:
            await asyncio.wait_for(self._event.wait(), self.timeout_s)
        except TimeoutError:
            self.timeouts += 1
            for vehicle in sorted(self.wait_set - self._answered):
                self._misses[vehicle] = self._misses.get(vehicle, 0) + 1
                if self._misses[vehicle] >= MISSES_BEFORE_LEAVING:
                    log.warning("lockstep: vehicle index %d left the wait set", vehicle)
                    self.wait_set.discard(vehicle)
        return True
