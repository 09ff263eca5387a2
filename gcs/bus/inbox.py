"""What every Bus implementation shares: the latest neighbour states, `gather`, staleness."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from gcs.bus.payload import AgentState, check_agent_name, encode


@dataclass(frozen=True)
class NeighbourState:
    """A neighbour as seen at tick time `stamp_s` (the time passed to `gather`).

    - state: its latest state, None if nothing ever arrived.
    - age_s: stamp_s minus the state's stamp (inf if none); both on the flight's time line.
    - fresh: its state for this tick (stamped >= stamp_s) arrived before gather returned.
    - stale: no state, or age_s above the bus's stale bound. The agent then does not use it:
      leaders hold their last command, followers use only their non-stale neighbours.
    """

    name: str
    state: AgentState | None
    age_s: float
    fresh: bool
    stale: bool


class Bus(Protocol):
    """One agent's view of the bus."""

    def publish(self, state: AgentState) -> None: ...

    def subscribe(self, names: Iterable[str]) -> None: ...

    def latest(self, name: str) -> AgentState | None: ...

    async def gather(
        self, names: Sequence[str], stamp_s: float, timeout_s: float
    ) -> dict[str, NeighbourState]: ...

    def close(self) -> None: ...


class NeighbourInbox:
    """Latest state per subscribed neighbour; `deliver` must run on the event loop's thread."""

    def __init__(self, stale_after_s: float) -> None:
        self.stale_after_s = stale_after_s
        self.subscribed: set[str] = set()
        self._latest: dict[str, AgentState] = {}
        self._waiters: list[asyncio.Future[None]] = []
        self.delivered = 0
        self.out_of_order = 0

    def deliver(self, state: AgentState) -> None:
        if state.name not in self.subscribed:
            return
        known = self._latest.get(state.name)
        if known is not None and state.stamp_s < known.stamp_s:
            self.out_of_order += 1  # an older state must not replace a newer one
            return
        self._latest[state.name] = state
        self.delivered += 1
        waiters, self._waiters = self._waiters, []
        for fut in waiters:
            if not fut.done():
                fut.set_result(None)

    def latest(self, name: str) -> AgentState | None:
        return self._latest.get(name)

    def complete(self, names: Sequence[str], stamp_s: float) -> bool:
        """Every one of these neighbours has a state stamped at or after `stamp_s`."""
        return not self._missing(names, stamp_s)

    def _missing(self, names: Sequence[str], stamp_s: float) -> bool:
        for name in names:
            state = self._latest.get(name)
            if state is None or state.stamp_s < stamp_s:
                return True
        return False

    async def gather(
        self, names: Sequence[str], stamp_s: float, timeout_s: float
    ) -> dict[str, NeighbourState]:
        unknown = [n for n in names if n not in self.subscribed]
        if unknown:
            raise ValueError(f"gather of {unknown}: not subscribed to them")
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while self._missing(names, stamp_s):
            remaining = deadline - loop.time()
            if remaining <= 0:
                break
            fut: asyncio.Future[None] = loop.create_future()
            self._waiters.append(fut)
            try:
                await asyncio.wait_for(fut, remaining)
            except TimeoutError:
                break
        return {name: self._view(name, stamp_s) for name in names}

    def _view(self, name: str, stamp_s: float) -> NeighbourState:
        state = self._latest.get(name)
        if state is None:
            return NeighbourState(name, None, math.inf, fresh=False, stale=True)
        age_s = stamp_s - state.stamp_s
        return NeighbourState(
            name, state, age_s, fresh=state.stamp_s >= stamp_s, stale=age_s > self.stale_after_s
        )


class InboxBus:
    """What MemoryBus and ZenohBus share; subclasses only move the bytes."""

    def __init__(self, agent: str, stale_after_s: float) -> None:
        self.agent = check_agent_name(agent)
        self._inbox = NeighbourInbox(stale_after_s)

    def _encode_own(self, state: AgentState) -> bytes:
        if state.name != self.agent:
            raise ValueError(f"bus of agent {self.agent} cannot publish {state.name}'s state")
        return encode(state)

    def latest(self, name: str) -> AgentState | None:
        return self._inbox.latest(name)

    def complete(self, names: Sequence[str], stamp_s: float) -> bool:
        return self._inbox.complete(names, stamp_s)

    async def gather(
        self, names: Sequence[str], stamp_s: float, timeout_s: float
    ) -> dict[str, NeighbourState]:
        return await self._inbox.gather(names, stamp_s, timeout_s)
