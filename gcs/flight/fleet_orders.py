"""Who decides for the fleet: the one process that flies it all, or a supervisor over the bus.

Two decisions are the fleet's, not an aircraft's: when everyone may arm (every pre-flight check
of every aircraft passed) and when the mission starts (everyone at its start point). With the
whole fleet in one process (`gcs fly`), the flight loop sees every aircraft and decides at once
(`WholeFleet`). With one agent process per aircraft (`gcs agent`, started by `gcs fly
--distributed`), each agent sees only its own: it reports its phase and pre-flight verdict on
the bus, and the supervisor, who sees all the reports, orders arm and go (`Supervised`). The
operator's commands (hold, resume, land, abort) reach an agent the same way and are applied by
the loop's operator room as `gcs ctl`'s are.

Mission time is agreed, not measured: `go` carries the instant the mission starts on the
fleet's time line (lockstep: the simulator's time, which every agent's clock follows; real
time: UTC, converted here to the agent's monotonic clock), and each agent counts its mission
time from that instant, so every agent computes the same reference at the same instant even if
its `go` arrived late (docs/bus.md). In lockstep the arm is an agreed instant too, and an agent
that reaches an instant a decision could fall on before it has heard the decision waits for it
(`gcs.flight.agreed_instants`), so the distributed flight repeats to the bit.
"""

from __future__ import annotations

import asyncio
import logging
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from gcs.bus.supervision import AgentStatus, OrderAck
from gcs.flight.agreed_instants import AgreedInstants
from gcs.flight.live_error import LiveError
from gcs.flight.operator import OperatorInbox, PendingCommand
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)
REPORT_EVERY_S = 0.2  # on the flight's clock, besides every change
ANSWER_WITHIN_S = 5.0  # the loop applies an operator order within a period
WORD_WITHIN_S = 10.0  # wall s an agent waits for the supervisor's word before flying on without
WORD_POLL_S = 0.002  # the word is set on zenoh's thread; waiting is rare and short
LinkQuality = Callable[[str], float | None]
ErrorOf = Callable[[str], LiveError]  # an aircraft's error now (asked only when reported)


class Submits(Protocol):
    def submit(self, text: str) -> PendingCommand: ...


class FleetDecisions(Protocol):
    async def settle(self, t_s: float) -> None:
        """Before period `t_s` is flown: whatever the fleet decides for it is known."""
        ...

    def cleared_to_arm(self, t_s: float) -> bool:
        """Every aircraft passed its pre-flight checks (asked once this process's have)."""
        ...

    def mission_start_s(self, t_s: float) -> float | None:
        """When the mission starts (asked once this process's aircraft are all at their start
        points); None: not yet."""
        ...

    def report(self, t_s: float, vehicles: dict[str, Vehicle], gate: str, failures: list[str],
               mission_start_s: float | None, link_quality: LinkQuality | None = None,
               guard_ticks: int = 0, error_of: ErrorOf | None = None) -> None:  # fmt: skip
        """Once a period, after the period's tick. `link_quality(name)`: the share of its
        frames that arrived lately (`gcs.flight.link_watch`); `error_of(name)`: its error at
        the latest tick (`gcs.flight.live_error`)."""
        ...


class WholeFleet:
    """Every aircraft is in this process: its own checks are everyone's, its READY is all."""

    async def settle(self, t_s: float) -> None:
        return None

    def cleared_to_arm(self, t_s: float) -> bool:
        return True

    def mission_start_s(self, t_s: float) -> float | None:
        return t_s

    def report(self, t_s: float, vehicles: dict[str, Vehicle], gate: str, failures: list[str],
               mission_start_s: float | None, link_quality: LinkQuality | None = None,
               guard_ticks: int = 0, error_of: ErrorOf | None = None) -> None:  # fmt: skip
        return None


class Supervised:
    """One aircraft's agent under a supervisor: `handle` runs on zenoh's thread, the rest on the loop."""

    def __init__(self, aircraft: str, lockstep: bool, operator: Submits, publish: Any = None) -> None:
        self.aircraft = aircraft
        self._lockstep = lockstep
        self._operator = operator
        self.publish = publish  # AgentStatus -> None (`gcs.bus.supervision.OrderServer.publish`)
        self._armed = threading.Event()
        self._start_s: float | None = None
        self._start_logged = False
        self._last: tuple[str, str] | None = None
        self._last_report_s = float("-inf")
        self._pid, self._host = os.getpid(), socket.gethostname()
        self.agreed = AgreedInstants()  # lockstep's decided instants
        self._phase: tuple[str, float] | None = None  # (value, since) as last reported
        self._gate: tuple[str, float] | None = None
        self._deaf = False  # the supervisor once kept us waiting past WORD_WITHIN_S
        self.word_waits = 0  # periods held for the supervisor's word (0 when it keeps ahead)

    # --- zenoh's thread -------------------------------------------------------------------
    def handle(self, order: dict[str, Any]) -> OrderAck:
        kind = order["order"]
        if kind == "ping":
            return self._ack(kind, True, f"agent for {self.aircraft}, pid {self._pid} on {self._host}")
        start = self._on_our_clock(order) if kind == "go" else None
        if kind == "go" and start is None:
            return self._ack(kind, False, f"go needs a start_s and a clock (sim or utc): {order}")
        if self._lockstep and kind in ("arm", "go", "as_of"):
            wrong = self.agreed.hear(order)
            if wrong is not None:
                return self._ack(kind, False, wrong)
        if kind == "as_of":
            if not self._lockstep:
                return self._ack(kind, False, "as_of is a lockstep order; this agent flies in real time")
            return self._ack(kind, True, f"heard through {self.agreed.heard_through_s:.3f} s")
        if kind == "arm":
            self._armed.set()
            at = "" if self.agreed.arm_at_s is None else f" at {self.agreed.arm_at_s:.3f} s"
            return self._ack(kind, True, "cleared to arm" + at)
        if kind == "go" and start is not None:
            self._start_s = start
            return self._ack(kind, True, f"mission starts at {start:.3f} s")
        pending = self._operator.submit(kind)  # hold, resume, land, abort: the operator room's
        if pending.done.wait(ANSWER_WITHIN_S) and pending.ack is not None:
            return self._ack(kind, pending.ack.accepted, pending.ack.detail)
        return self._ack(kind, False, "the flight did not answer in time")

    def _on_our_clock(self, order: dict[str, Any]) -> float | None:
        start, clock = order.get("start_s"), order.get("clock")
        if not isinstance(start, int | float):
            return None
        if clock == "sim" and self._lockstep:
            return float(start)
        if clock == "utc" and not self._lockstep:
            return float(start) - time.time() + time.monotonic()
        return None

    def _ack(self, order: str, accepted: bool, detail: str) -> OrderAck:
        return OrderAck(self.aircraft, order, accepted, detail, self._pid, self._host)

    # --- the loop -------------------------------------------------------------------------
    async def settle(self, t_s: float) -> None:
        if not self._lockstep or self._deaf:
            return
        gate_open = self._gate[1] if self._gate is not None and self._gate[0] == "open" else None
        ready = self._phase[1] if self._phase is not None and self._phase[0] == "ready" else None
        if self.agreed.may_go_on(t_s, gate_open, ready):
            return
        since = time.monotonic()
        while not self.agreed.may_go_on(t_s, gate_open, ready):
            if time.monotonic() - since >= WORD_WITHIN_S:
                self._deaf = True
                log.error(
                    "%s: no word from the supervisor for %.0f s at %.3f s: flying on without it"
                    " (this flight will not repeat)", self.aircraft, WORD_WITHIN_S, t_s,
                )  # fmt: skip
                return
            await asyncio.sleep(WORD_POLL_S)
        self.word_waits += 1
        log.debug("%s: waited %.3f s for the supervisor's word at %.3f s",
                  self.aircraft, time.monotonic() - since, t_s)  # fmt: skip

    def cleared_to_arm(self, t_s: float) -> bool:
        if self._lockstep and not self._deaf:
            return self.agreed.arm_at_s is not None and t_s >= self.agreed.arm_at_s
        return self._armed.is_set()

    def mission_start_s(self, t_s: float) -> float | None:
        start = self._start_s
        if start is None or t_s < start:
            return None
        if t_s - start > 0.1 and not self._start_logged:
            log.warning("%s: the go came %.2f s late; its mission time counts from the agreed start",
                        self.aircraft, t_s - start)  # fmt: skip
        self._start_logged = True
        return start

    def report(self, t_s: float, vehicles: dict[str, Vehicle], gate: str, failures: list[str],
               mission_start_s: float | None, link_quality: LinkQuality | None = None,
               guard_ticks: int = 0, error_of: ErrorOf | None = None) -> None:  # fmt: skip
        v = vehicles[self.aircraft]
        if self._phase is None or self._phase[0] != v.phase.value:
            self._phase = (v.phase.value, t_s)
        if self._gate is None or self._gate[0] != gate:
            self._gate = (gate, t_s)
        if self.publish is None:
            return
        key = (v.phase.value, gate)
        if key == self._last and t_s - self._last_report_s < REPORT_EVERY_S:
            return
        self._last, self._last_report_s = key, t_s
        error = LiveError() if error_of is None else error_of(self.aircraft)
        self.publish(AgentStatus(
            self.aircraft, t_s, v.phase.value, gate, tuple(failures),
            None if v.error is None else str(v.error), mission_start_s, self._pid, self._host,
            None if link_quality is None else link_quality(self.aircraft), guard_ticks,
            self._phase[1], self._gate[1], error.formation_m, error.velocity_m_s,
        ))  # fmt: skip


class SupervisedGroup:
    """The agents of several aircraft in one process (`gcs agent --aircraft A --aircraft B`).
    Each aircraft keeps its own orders and reports, so the supervisor sees one agent per
    aircraft as ever; the loop, which flies them together, goes by all of theirs."""

    def __init__(self, members: list[Supervised]) -> None:
        self.members = members

    @property
    def word_waits(self) -> int:
        return max(m.word_waits for m in self.members)

    async def settle(self, t_s: float) -> None:
        for m in self.members:
            await m.settle(t_s)

    def cleared_to_arm(self, t_s: float) -> bool:
        return all(m.cleared_to_arm(t_s) for m in self.members)

    def mission_start_s(self, t_s: float) -> float | None:
        """The agreed start once every aircraft has it (one `go` carries it to all)."""
        starts = [m.mission_start_s(t_s) for m in self.members]
        return None if None in starts else max(s for s in starts if s is not None)

    def report(self, t_s: float, vehicles: dict[str, Vehicle], gate: str, failures: list[str],
               mission_start_s: float | None, link_quality: LinkQuality | None = None,
               guard_ticks: int = 0, error_of: ErrorOf | None = None) -> None:  # fmt: skip
        for m in self.members:
            m.report(t_s, vehicles, gate, failures, mission_start_s, link_quality, guard_ticks, error_of)


class OnceForTheGroup:
    """An operator order reaches a group's process once per aircraft (the supervisor asks each
    aircraft's agent); the loop must apply it once. The same order again within
    `ANSWER_WITHIN_S` is the same order: every aircraft's answer is the one the loop gave."""

    def __init__(self, inbox: OperatorInbox) -> None:
        self._inbox = inbox
        self._lock = threading.Lock()
        self._recent: dict[str, tuple[float, PendingCommand]] = {}

    def submit(self, text: str) -> PendingCommand:
        key, now = text.strip().lower(), time.monotonic()
        with self._lock:
            recent = self._recent.get(key)
            if recent is not None and now - recent[0] < ANSWER_WITHIN_S:
                return recent[1]
            pending = self._inbox.submit(text)
            self._recent[key] = (now, pending)
            return pending
