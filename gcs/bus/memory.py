"""An in-process Bus for unit tests: same semantics as ZenohBus, no sockets, no threads."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from gcs.bus.inbox import NeighbourInbox, NeighbourState
from gcs.bus.payload import AgentState, check_agent_name, decode, encode


class MemoryHub:
    """Stands for the network: every bus made from one hub hears the others."""

    def __init__(self, stale_after_s: float = 0.1) -> None:
        self.stale_after_s = stale_after_s
        self._buses: list[MemoryBus] = []

    def bus(self, agent: str) -> MemoryBus:
        bus = MemoryBus(self, check_agent_name(agent))
        self._buses.append(bus)
        return bus

    def _publish(self, data: bytes) -> None:
        # Through the wire format, so tests exercise the same encoding zenoh carries.
        state = decode(data)
        for bus in list(self._buses):
            bus._inbox.deliver(state)

    def _remove(self, bus: MemoryBus) -> None:
        if bus in self._buses:
            self._buses.remove(bus)


class MemoryBus:
    def __init__(self, hub: MemoryHub, agent: str) -> None:
        self.agent = agent
        self._hub = hub
        self._inbox = NeighbourInbox(hub.stale_after_s)

    def publish(self, state: AgentState) -> None:
        if state.name != self.agent:
            raise ValueError(f"bus of agent {self.agent} cannot publish {state.name}'s state")
        self._hub._publish(encode(state))

    def subscribe(self, names: Iterable[str]) -> None:
        self._inbox.subscribed.update(check_agent_name(n) for n in names)

    def latest(self, name: str) -> AgentState | None:
        return self._inbox.latest(name)

    async def gather(
        self, names: Sequence[str], stamp_s: float, timeout_s: float
    ) -> dict[str, NeighbourState]:
        return await self._inbox.gather(names, stamp_s, timeout_s)

    def close(self) -> None:
        self._hub._remove(self)
