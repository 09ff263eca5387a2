"""Seeded link impairments on simulated time: loss, latency, jitter, duplication.

Applied to what a vehicle sends. A fresh numpy Generator per link, seeded from
(fleet seed, vehicle index, link index), keeps runs reproducible.
"""

from __future__ import annotations

import heapq

import numpy as np

from firmware_sim.config import ImpairmentConfig


class ImpairedOutbox:
    """Holds datagrams until their simulated release time."""

    def __init__(self, config: ImpairmentConfig, seed: tuple[int, ...]):
        self.config = config
        self.clean = config.is_clean  # checked for every datagram
        self._rng = np.random.default_rng(list(seed))
        self._queue: list[tuple[int, int, bytes]] = []
        self._order = 0
        self.dropped = 0
        self.duplicated = 0

    def push(self, datagram: bytes, now_us: int) -> list[bytes]:
        """Datagrams to send now; the rest wait in the queue for `release`."""
        if self.clean:
            return [datagram]
        c = self.config
        if c.loss_prob and self._rng.random() < c.loss_prob:
            self.dropped += 1
            return []
        copies = 1
        if c.duplicate_prob and self._rng.random() < c.duplicate_prob:
            copies, self.duplicated = 2, self.duplicated + 1
        ready = []
        for _ in range(copies):
            delay_ms = c.latency_ms + (self._rng.uniform(0.0, c.jitter_ms) if c.jitter_ms else 0.0)
            release_us = now_us + round(delay_ms * 1000)
            if release_us <= now_us:
                ready.append(datagram)
            else:
                self._order += 1
                heapq.heappush(self._queue, (release_us, self._order, datagram))
        return ready

    @property
    def pending(self) -> bool:
        return bool(self._queue)

    @property
    def pending_count(self) -> int:
        return len(self._queue)

    @property
    def next_release_us(self) -> int:
        return self._queue[0][0] if self._queue else 1 << 62

    def release(self, now_us: int) -> list[bytes]:
        out = []
        while self._queue and self._queue[0][0] <= now_us:
            out.append(heapq.heappop(self._queue)[2])
        return out
