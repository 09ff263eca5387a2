"""An in-process Bus for unit tests: same semantics as ZenohBus, no sockets, no threads."""

from __future__ import annotations

from collections.abc import Iterable

from gcs.bus.inbox import InboxBus
from gcs.bus.payload import AgentState, check_agent_name, decode, encode


class MemoryHub:
    """Stands for the network: every bus made from one hub hears the others."""

    def __init__(self, stale_after_s: float = 0.1) -> None:
        self.stale_after_s = stale_after_s
        self._buses: list[MemoryBus] = []

    def bus(self, agent: str) -> MemoryBus:
        bus = MemoryBus(self, agent)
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


class MemoryBus(InboxBus):
    def __init__(self, hub: MemoryHub, agent: str) -> None:
        super().__init__(agent, hub.stale_after_s)
        self._hub = hub

    def publish(self, state: AgentState) -> None:
        self._hub._publish(self._encode_own(state))

    def subscribe(self, names: Iterable[str]) -> None:
        self._inbox.subscribed.update(check_agent_name(n) for n in names)

    def close(self) -> None:
        self._hub._remove(self)


class MemoryTransit:
    """Stands for the transit keys (gcs.bus.transit_channel) of every process made from it."""

    def __init__(self) -> None:
        self._latest: dict[str, AgentState] = {}

    def publish(self, state: AgentState) -> None:
        self._latest[state.name] = decode(encode(state))  # through the wire format, as zenoh's

    async def states_before(self, names: tuple[str, ...], t_s: float) -> dict[str, AgentState]:
        """As the zenoh channel's in real time: each one's newest."""
        return {n: s for n in names if (s := self._latest.get(n)) is not None}
