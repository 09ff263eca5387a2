"""Where each aircraft is while its autopilot flies it to a point, between agent processes.

Before the mission (take-off, the way to the start point) and after it (moving aside to land,
the descent), agent processes tell each other their aircraft's states on keys of their own,
`<prefix>/agent/<name>/transit` (inside the `<prefix>/agent/<name>/**` a secured bus lets each
agent put), for the transit guard (gcs.flight.transit_peers). Not on the mission's keys
(`.../state`): every process places the landing spots from the states of one tick read there,
and states of other instants put there would reach each process at times of its own, so the
spots would differ between processes.

States are screened as the mission's are (gcs.bus.screen). What a period reads: in real time,
each peer's newest (nothing waits). In lockstep, each peer's state of two periods before, which
it put before it answered that period, so before the fleet stepped on twice. (Of the period
just before, the router had not yet passed it on in 378-509 of each triangle agent's ~2,200
periods, each then waiting; of two before, in 103-155, 1.1-2.4 s of wall time per agent over the
flight; 2026-12-18.) Where it has not arrived yet, that peer is waited for (bounded) if it put
the one before: so a repeated lockstep flight reads the same states, and a peer that stopped
putting (its process ended) costs one wait, not one per period. Not waited for: a peer's first
state after a gap (before its first, in the mission), which is read if it has arrived; a guard
acting on that one period could make two runs differ.
"""

from __future__ import annotations

import asyncio
import collections
import dataclasses
import logging
import threading
import time
from typing import Any, Protocol

import zenoh

from gcs.bus.payload import AgentState, BusPayloadError, check_agent_name, decode, encode
from gcs.bus.screen import StateScreen
from gcs.bus.zenoh_bus import ZenohSession

log = logging.getLogger(__name__)


def transit_key(prefix: str, name: str) -> str:
    return f"{prefix}/agent/{check_agent_name(name)}/transit"


_KEPT = 4  # states per peer: a peer a period or two ahead still has the one asked for
_POLL_S = 0.0005
_SAME_S = 1e-6  # stamps of one period, put by two processes (float sums of the period)
_BEHIND = 2  # periods: the state a lockstep period reads (the module says why)


class TransitBoard(Protocol):
    def publish(self, state: AgentState) -> None: ...

    async def states_before(self, names: tuple[str, ...], t_s: float) -> dict[str, AgentState]: ...


class TransitChannel:
    """This process's aircraft's transit states out, the peers' in, on the process's session.

    `period_s`: the flight's period; `lockstep_wait_s`: how long a period may wait for a peer's
    state in lockstep (0: real time, nothing waits)."""

    def __init__(
        self, session: ZenohSession, own: tuple[str, ...], peers: tuple[str, ...], period_s: float,
        lockstep_wait_s: float = 0.0,
    ) -> None:  # fmt: skip
        prefix, z = session.config.prefix, session.zenoh
        self._wire = session.wire_time
        self._period_s, self._wait_s = period_s, lockstep_wait_s
        self._screen = StateScreen(session.config.max_speed_m_s)
        self._lock = threading.Lock()  # the screen and the kept states: samples arrive on zenoh's threads
        self._kept: dict[str, collections.deque[AgentState]] = {
            n: collections.deque(maxlen=_KEPT) for n in peers
        }
        self.refused = 0
        self.reads = self.waits = 0  # lockstep periods read, and those that waited for a peer
        self.waited_s = 0.0
        # blocked, not dropped, when a queue is full, as the mission's (gcs.bus.zenoh_bus): a
        # lockstep period waits for these
        block = zenoh.CongestionControl.BLOCK
        self._publishers = {
            name: z.declare_publisher(transit_key(prefix, name), express=True, congestion_control=block)
            for name in own
        }
        self._subscribers = [
            z.declare_subscriber(
                transit_key(prefix, name), lambda sample, name=name: self._on_sample(name, sample)
            )
            for name in peers
        ]

    def publish(self, state: AgentState) -> None:
        wire = dataclasses.replace(state, stamp_s=self._wire.to_wire(state.stamp_s))
        self._publishers[state.name].put(encode(wire))

    def latest(self, name: str) -> AgentState | None:
        kept = self._kept.get(name)
        return kept[-1] if kept else None

    async def states_before(self, names: tuple[str, ...], t_s: float) -> dict[str, AgentState]:
        """Each peer's state for period `t_s`: in real time its newest; in lockstep its state of
        two periods before `t_s` (else its newest before that), waited for as the module says."""
        if self._wait_s <= 0.0:
            return {n: s for n in names if (s := self.latest(n)) is not None}
        asked_s = t_s - _BEHIND * self._period_s
        self.reads += 1
        deadline = time.monotonic() + self._wait_s
        if any(self._expected(n, asked_s) for n in names):
            self.waits += 1
            while time.monotonic() < deadline and any(self._expected(n, asked_s) for n in names):
                await asyncio.sleep(_POLL_S)
            self.waited_s += time.monotonic() - (deadline - self._wait_s)
        return {n: s for n in names if (s := self._at_or_before(n, asked_s)) is not None}

    def _expected(self, name: str, asked_s: float) -> bool:
        """It put the state of the period before the one asked for, not yet the one asked for."""
        newest = self.latest(name)
        return newest is not None and abs(newest.stamp_s - (asked_s - self._period_s)) < _SAME_S

    def _at_or_before(self, name: str, asked_s: float) -> AgentState | None:
        with self._lock:  # zenoh's threads append meanwhile
            kept = [s for s in self._kept.get(name, ()) if s.stamp_s < asked_s + _SAME_S]
        return kept[-1] if kept else None

    def close(self) -> None:
        for declared in (*self._publishers.values(), *self._subscribers):
            declared.undeclare()
        self._publishers.clear()
        self._subscribers.clear()

    def _on_sample(self, name: str, sample: Any) -> None:
        try:
            state = decode(sample.payload.to_bytes())
        except BusPayloadError as err:
            self._refuse(name, str(err))
            return
        state = dataclasses.replace(state, stamp_s=self._wire.from_wire(state.stamp_s))
        with self._lock:
            refusal = self._screen.check(name, state)
            if refusal is None:
                self._kept[name].append(state)
        if refusal is not None:
            self._refuse(name, refusal.value)

    def _refuse(self, name: str, why: str) -> None:
        self.refused += 1
        if self.refused == 1:
            log.warning(
                "refused a transit state on %s's key: %s; further ones are counted, not logged", name, why
            )
