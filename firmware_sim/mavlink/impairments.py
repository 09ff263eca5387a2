"""Seeded link impairments on simulated time: loss (independent or in bursts), latency, jitter,
duplication, reordering and outages.

One `ImpairedQueue` per direction of each link: what a vehicle sends (the link's outbox) and what
it receives (its inbox). A queue's generators are seeded from (fleet seed, vehicle index, link
index, direction), one generator per kind of draw, so that adding jitter, say, does not change
which datagrams are lost. Release times are simulated microseconds and the fleet's loop asks
every queue for `next_release_us`, so a lockstep run releases each datagram at the same
simulated time however fast the wall clock goes.

Datagrams reorder two ways: jitter wider than the gap between two datagrams lets the later one
overtake (their release times cross), and `reorder_prob` holds one back until the next one has
gone, so the two swap (or for at most REORDER_HOLD_MAX_US when nothing follows).
"""

from __future__ import annotations

import heapq
from typing import Generic, TypeVar

import numpy as np

from firmware_sim.config import ImpairmentConfig
from firmware_sim.mavlink.burst_loss import loss_model

T = TypeVar("T")
DOWN, UP = 0, 1  # a queue's direction in its seed: what the vehicle sends / what it receives
REORDER_HOLD_MAX_US = 100_000  # how long a datagram held back waits for one to follow it
NEVER_US = 1 << 62


class ImpairedQueue(Generic[T]):
    """Holds items (datagrams) until their simulated release time."""

    def __init__(self, config: ImpairmentConfig, seed: tuple[int, ...]):
        self.config = config
        self.clean = config.is_clean  # checked for every datagram
        streams = np.random.SeedSequence(list(seed)).spawn(4)
        loss, self._duplicate_rng, self._delay_rng, self._reorder_rng = map(np.random.default_rng, streams)
        self._loss = loss_model(config, loss)
        self._outages_us = tuple((round(a * 1e6), round(b * 1e6)) for a, b in config.outages_s)
        self._queue: list[tuple[int, int, T]] = []
        self._held: tuple[int, T] | None = None  # held back by reorder_prob, with its release time
        self._held_deadline_us = NEVER_US
        self._order = 0
        self.dropped = 0
        self.duplicated = 0
        self.held_back = 0

    def push(self, item: T, now_us: int) -> list[T]:
        """Items to deliver now; the rest wait in the queue for `release`."""
        if self.clean:
            return [item]
        c = self.config
        # The loss model steps even during an outage, so an outage does not move later losses.
        lost = self._loss is not None and self._loss.lost()
        if lost or any(start <= now_us < end for start, end in self._outages_us):
            self.dropped += 1
            return []
        ready = self._schedule(item, now_us)
        if c.duplicate_prob and self._duplicate_rng.random() < c.duplicate_prob:
            self.duplicated += 1
            ready += self._schedule(item, now_us)
        return ready

    def _schedule(self, item: T, now_us: int) -> list[T]:
        c = self.config
        delay_ms = c.latency_ms + (self._delay_rng.uniform(0.0, c.jitter_ms) if c.jitter_ms else 0.0)
        release_us = now_us + round(delay_ms * 1000)
        held = self._held
        if held is None and c.reorder_prob and self._reorder_rng.random() < c.reorder_prob:
            self._held, self._held_deadline_us = (release_us, item), release_us + REORDER_HOLD_MAX_US
            self.held_back += 1
            return []
        ready = self._enqueue(item, release_us, now_us)
        if held is not None:  # the one held back goes right after this one
            self._held, self._held_deadline_us = None, NEVER_US
            ready += self._enqueue(held[1], max(held[0], release_us), now_us)
        return ready

    def _enqueue(self, item: T, release_us: int, now_us: int) -> list[T]:
        if release_us <= now_us:
            return [item]
        self._order += 1  # ties leave in the order they came
        heapq.heappush(self._queue, (release_us, self._order, item))
        return []

    @property
    def pending(self) -> bool:
        return bool(self._queue) or self._held is not None

    @property
    def pending_count(self) -> int:
        return len(self._queue) + (self._held is not None)

    @property
    def next_release_us(self) -> int:
        """The earliest simulated time at which `release` has something to give."""
        return min(self._queue[0][0] if self._queue else NEVER_US, self._held_deadline_us)

    def release(self, now_us: int) -> list[T]:
        if self._held is not None and self._held_deadline_us <= now_us:  # nothing came after it
            self._order += 1
            heapq.heappush(self._queue, (self._held_deadline_us, self._order, self._held[1]))
            self._held, self._held_deadline_us = None, NEVER_US
        out = []
        while self._queue and self._queue[0][0] <= now_us:
            out.append(heapq.heappop(self._queue)[2])
        return out
