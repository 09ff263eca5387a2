"""The zenoh Bus: one session per process, one ZenohBus per agent living in that process.

Defaults keep everything on this machine: peer mode, multicast and gossip scouting off, and
explicit endpoints on tcp/127.0.0.1 (listen on an ephemeral port unless told otherwise). A real
deployment (one agent per companion computer) only changes `BusConfig.listen` / `connect`.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import zenoh

from gcs.bus.inbox import InboxBus
from gcs.bus.payload import AgentState, BusPayloadError, check_agent_name, decode

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BusConfig:
    prefix: str = "formation"
    mode: str = "peer"
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = ()
    stale_after_s: float = 0.1  # five 50 Hz periods

    def zenoh_config(self) -> zenoh.Config:
        return zenoh.Config.from_json5(
            json.dumps(
                {
                    "mode": self.mode,
                    "listen": {"endpoints": list(self.listen)},
                    "connect": {"endpoints": list(self.connect)},
                    # Multicast scouting would join 224.0.0.224 on every interface and gossip
                    # would spread our locators: neither may happen unless configured.
                    "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
                }
            )
        )


def state_key(prefix: str, name: str) -> str:
    return f"{prefix}/agent/{check_agent_name(name)}/state"


class ZenohSession:
    """The process's one zenoh session; make each agent's bus with `bus(name)`."""

    def __init__(self, config: BusConfig = BusConfig()) -> None:
        self.config = config
        self._session = zenoh.open(config.zenoh_config())
        self._buses: list[ZenohBus] = []
        log.info("zenoh session %s open (listen %s, connect %s)",
                 self._session.zid(), config.listen, config.connect)  # fmt: skip

    def bus(self, agent: str) -> ZenohBus:
        """An agent's bus; call from inside the running event loop that will await gather."""
        bus = ZenohBus(self, agent, asyncio.get_running_loop())
        self._buses.append(bus)
        return bus

    def peers(self) -> int:
        return len(list(self._session.info.peers_zid()))

    def close(self) -> None:
        for bus in list(self._buses):
            bus.close()
        self._session.close()

    def __enter__(self) -> ZenohSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ZenohBus(InboxBus):
    def __init__(self, session: ZenohSession, agent: str, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__(agent, session.config.stale_after_s)
        self._owner = session
        self._loop = loop
        self._prefix = session.config.prefix
        self._publisher: Any = None
        self._subscribers: dict[str, Any] = {}
        self.bad_payloads = 0

    def publish(self, state: AgentState) -> None:
        data = self._encode_own(state)
        if self._publisher is None:
            # express: send at once instead of batching; a tick waits for these samples.
            self._publisher = self._owner._session.declare_publisher(
                state_key(self._prefix, self.agent), express=True
            )
        self._publisher.put(data)

    def subscribe(self, names: Iterable[str]) -> None:
        """One subscriber per neighbour key, so nothing else even reaches this agent."""
        for name in names:
            if name in self._subscribers:
                continue
            self._inbox.subscribed.add(check_agent_name(name))
            self._subscribers[name] = self._owner._session.declare_subscriber(
                state_key(self._prefix, name), self._on_sample
            )

    def close(self) -> None:
        for sub in self._subscribers.values():
            sub.undeclare()
        self._subscribers.clear()
        if self._publisher is not None:
            self._publisher.undeclare()
            self._publisher = None
        if self in self._owner._buses:
            self._owner._buses.remove(self)

    def _on_sample(self, sample: Any) -> None:
        # On a zenoh thread: decode here (pure), then hand over to the loop's thread.
        try:
            state = decode(sample.payload.to_bytes())
        except BusPayloadError as err:
            self.bad_payloads += 1
            log.warning("agent %s: bad payload on %s: %s", self.agent, sample.key_expr, err)
            return
        with contextlib.suppress(RuntimeError):  # the loop has closed: we are shutting down
            self._loop.call_soon_threadsafe(self._inbox.deliver, state)
