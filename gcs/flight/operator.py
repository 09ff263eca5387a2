"""Operator commands (`gcs ctl hold|resume|land|abort`): received anywhere, applied by the loop.

Commands arrive on other threads (the zenoh queryable's, `gcs.bus.operator_channel`) or from a
test's script; the loop applies them at the start of a period, before that period's tick, and
each one is answered (accepted or refused, with why) and recorded as an `operator` event whose
mission time lets `gcs replay` apply a hold at the same tick.

- hold: the reference stops where it is (`HoldableReference`): the formation keeps its shape
  and holds still; resume: it goes on. Only in the mission.
- land: everyone lands where they are (aircraft above another move aside first, as at the end).
- abort: everyone lands at once, straight down, and disarms the moment it is on the ground.
"""

from __future__ import annotations

import enum
import queue
import threading
from dataclasses import dataclass, field
from typing import Any


class Command(enum.Enum):
    HOLD = "hold"
    RESUME = "resume"
    LAND = "land"
    ABORT = "abort"


@dataclass(frozen=True)
class Ack:
    command: str
    accepted: bool
    detail: str
    t_s: float | None = None
    tau_s: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"command": self.command, "accepted": self.accepted, "detail": self.detail,
                "t_s": self.t_s, "tau_s": self.tau_s}  # fmt: skip


@dataclass
class PendingCommand:
    text: str
    done: threading.Event = field(default_factory=threading.Event)
    ack: Ack | None = None

    def answer(self, ack: Ack) -> None:
        self.ack = ack
        self.done.set()


class OperatorInbox:
    """Thread-safe: `submit` from anywhere, the loop `take`s once a period."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue[PendingCommand] = queue.SimpleQueue()

    def submit(self, text: str) -> PendingCommand:
        pending = PendingCommand(text.strip().lower())
        self._queue.put(pending)
        return pending

    def take(self) -> list[PendingCommand]:
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out


def parse(text: str) -> Command | None:
    try:
        return Command(text)
    except ValueError:
        return None
