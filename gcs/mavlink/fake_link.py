"""An in-memory `Link` pair with seeded loss and latency, for tests without sockets."""

from __future__ import annotations

import asyncio
import random

from gcs.mavlink.transport import Receiver


class FakeLink:
    """One end of a pair made by `FakeLink.pair`; delivery is scheduled on the running loop."""

    def __init__(self, loss: float, latency_s: float, rng: random.Random) -> None:
        self._loss = loss
        self._latency_s = latency_s
        self._rng = rng
        self._receiver: Receiver | None = None
        self._other: FakeLink | None = None
        self._closed = False
        self.sent: list[bytes] = []  # everything offered to send, for assertions
        self.dropped = 0

    @classmethod
    def pair(cls, loss: float = 0.0, latency_s: float = 0.0, seed: int = 0) -> tuple[FakeLink, FakeLink]:
        rng = random.Random(seed)
        a, b = cls(loss, latency_s, rng), cls(loss, latency_s, rng)
        a._other, b._other = b, a
        return a, b

    def set_receiver(self, receiver: Receiver | None) -> None:
        self._receiver = receiver

    def send(self, data: bytes) -> None:
        self._send(data, lossy=True)

    def send_reliably(self, data: bytes) -> None:
        """Exempt from loss, as the mock fleet exempts its lockstep period requests."""
        self._send(data, lossy=False)

    def _send(self, data: bytes, lossy: bool) -> None:
        if self._closed:
            return
        self.sent.append(data)
        if lossy and self._loss and self._rng.random() < self._loss:
            self.dropped += 1
            return
        other = self._other
        assert other is not None
        if self._latency_s > 0:
            asyncio.get_running_loop().call_later(self._latency_s, other._deliver, data)
        else:
            other._deliver(data)

    def close(self) -> None:
        self._closed = True

    def _deliver(self, data: bytes) -> None:
        if not self._closed and self._receiver is not None:
            self._receiver(data)
