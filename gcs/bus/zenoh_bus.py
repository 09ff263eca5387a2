"""The zenoh Bus: one session per process, one ZenohBus per agent living in that process.

Defaults keep everything on this machine: peer mode, multicast and gossip scouting off, and
explicit endpoints on tcp/127.0.0.1 (listen on an ephemeral port unless told otherwise). A real
deployment (one agent per companion computer) only changes `BusConfig.listen` / `connect`.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import dataclasses
import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from gcs.bus.inbox import InboxBus
from gcs.bus.payload import AgentState, BusPayloadError, check_agent_name, decode
from gcs.bus.screen import MAX_SPEED_M_S, StateScreen
from gcs.bus.wire_time import SharedClock, WireTime

log = logging.getLogger(__name__)


class BusConfigError(ValueError):
    """A `--zenoh-config` file zenoh cannot read; says which file and why."""


@dataclass(frozen=True)
class BusConfig:
    prefix: str = "formation"
    mode: str = "peer"
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = ()
    stale_after_s: float = 0.1  # five 50 Hz periods
    # zenoh's own JSON5 configuration (TLS, authentication, access control: docs/security.md);
    # the settings above are laid over it
    config_file: Path | None = None
    max_speed_m_s: float = MAX_SPEED_M_S  # a neighbour state faster than this is refused

    def zenoh_config(self) -> zenoh.Config:
        ours = {
            "mode": self.mode,
            "listen/endpoints": list(self.listen),
            # A router that went away is tried again every 0.2 s, then at most every
            # second (zenoh: from 1 s, doubling to 4 s): a router restarted within the
            # silent-peer bound (gcs.flight.silent_peers) must be met again within it.
            "connect/endpoints": list(self.connect),
            "connect/retry": {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 1.5},
            # Multicast scouting would join 224.0.0.224 on every interface and gossip would
            # spread our locators: neither may happen, whatever a configuration file says.
            "scouting/multicast/enabled": False,
            "scouting/gossip/enabled": False,
        }
        config = zenoh.Config() if self.config_file is None else _config_file(self.config_file)
        for key, value in ours.items():
            config.insert_json5(key, json.dumps(value))
        return config


def _config_file(path: Path) -> zenoh.Config:
    if not path.is_file():
        raise BusConfigError(f"{path}: no such zenoh configuration file")
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as exc:
        raise BusConfigError(f"{path}: not a zenoh configuration zenoh can read: {exc}") from None


def _restamped(state: AgentState, stamp_s: float) -> AgentState:
    return state if stamp_s == state.stamp_s else dataclasses.replace(state, stamp_s=stamp_s)


def state_key(prefix: str, name: str) -> str:
    return f"{prefix}/agent/{check_agent_name(name)}/state"


class ZenohSession:
    """The process's one zenoh session; make each agent's bus with `bus(name)`.

    Every state is put on zenoh, for whoever listens in other processes. Agents of this same
    session get their neighbours' states handed over in memory at publish time, so that a
    neighbour in the same process costs neither a zenoh callback (a Python call on a zenoh
    thread, taking the GIL, per subscriber and sample) nor a hop back to the event loop; this
    was most of a 100-agent tick (docs/benchmarks.md). A neighbour in another process gets one
    zenoh subscriber per session, however many local agents listen to it; its samples are
    decoded on the zenoh thread and handed to the loop in bursts.
    """

    def __init__(self, config: BusConfig = BusConfig(), wire_time: WireTime | None = None) -> None:
        """`wire_time`: the time line stamps travel on (`gcs.bus.wire_time`; default: every
        process shares the flight clock, as in lockstep)."""
        self.config = config
        self.wire_time: WireTime = SharedClock() if wire_time is None else wire_time
        self._session = zenoh.open(config.zenoh_config())
        self._buses: list[ZenohBus] = []
        self._listeners: dict[str, list[ZenohBus]] = {}  # neighbour name -> local buses
        self._local: set[str] = set()  # agents with a bus in this session
        self._subscribers: dict[str, Any] = {}
        self._arrived: collections.deque[tuple[str, AgentState | BusPayloadError]] = collections.deque()
        self._drain_scheduled = False
        self._screen = StateScreen(config.max_speed_m_s)
        self.refused: dict[str, int] = {}  # states from other processes refused, by kind
        log.info("zenoh session %s open (listen %s, connect %s)",
                 self._session.zid(), config.listen, config.connect)  # fmt: skip

    def bus(self, agent: str) -> ZenohBus:
        """An agent's bus; call from inside the running event loop that will await gather."""
        bus = ZenohBus(self, agent, asyncio.get_running_loop())
        self._buses.append(bus)
        self._local.add(bus.agent)
        remote = self._subscribers.pop(bus.agent, None)
        if remote is not None:  # it was listened to as a remote agent: it is local now
            remote.undeclare()
        return bus

    def peers(self) -> int:
        return len(list(self._session.info.peers_zid()))

    @property
    def zenoh(self) -> zenoh.Session:
        """The zenoh session itself, for the bus's other channels (`gcs.bus.operator_channel`)."""
        return self._session

    def close(self) -> None:
        for bus in list(self._buses):
            bus.close()
        self._session.close()

    def __enter__(self) -> ZenohSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _listen(self, name: str, bus: ZenohBus) -> None:
        listeners = self._listeners.setdefault(name, [])
        if bus not in listeners:
            listeners.append(bus)
        if name not in self._subscribers and name not in self._local:
            loop = bus._loop
            self._subscribers[name] = self._session.declare_subscriber(
                state_key(self.config.prefix, name), lambda sample: self._on_sample(name, sample, loop)
            )

    def _unlisten(self, bus: ZenohBus) -> None:
        for name, listeners in list(self._listeners.items()):
            if bus in listeners:
                listeners.remove(bus)
            if not listeners:
                del self._listeners[name]
                remote = self._subscribers.pop(name, None)
                if remote is not None:
                    remote.undeclare()
        self._local.discard(bus.agent)

    def _on_sample(self, name: str, sample: Any, loop: asyncio.AbstractEventLoop) -> None:
        # On a zenoh thread: decode here (pure), queue, and wake the loop once per burst (each
        # wake-up is a write to the loop's self-pipe and a turn of the loop).
        try:
            state: AgentState | BusPayloadError = self._off_the_wire(decode(sample.payload.to_bytes()))
        except BusPayloadError as err:
            state = err
        self._arrived.append((name, state))
        if not self._drain_scheduled:
            self._drain_scheduled = True
            with contextlib.suppress(RuntimeError):  # the loop has closed: we are shutting down
                loop.call_soon_threadsafe(self._drain)

    def _off_the_wire(self, state: AgentState) -> AgentState:
        return _restamped(state, self.wire_time.from_wire(state.stamp_s))

    def _on_the_wire(self, state: AgentState) -> AgentState:
        return _restamped(state, self.wire_time.to_wire(state.stamp_s))

    def _deliver_local(self, state: AgentState) -> None:
        for bus in self._listeners.get(state.name, ()):
            bus._inbox.deliver(state)

    def _drain(self) -> None:
        # Cleared before popping: a sample queued from now on schedules another drain.
        self._drain_scheduled = False
        while self._arrived:
            name, state = self._arrived.popleft()
            if isinstance(state, BusPayloadError):
                self._refuse(name, "bad payload", f" ({state})")
                continue
            refusal = self._screen.check(name, state)
            if refusal is not None:
                self._refuse(name, refusal.value)
                continue
            for bus in self._listeners.get(name, ()):
                bus._inbox.deliver(state)

    def _refuse(self, name: str, kind: str, detail: str = "") -> None:
        self.refused[kind] = self.refused.get(kind, 0) + 1
        for bus in self._listeners.get(name, ()):
            bus.bad_payloads += 1
        if self.refused[kind] == 1:
            log.warning("refused a state on %s's key: %s%s; further ones are counted, not logged",
                        name, kind, detail)  # fmt: skip


class ZenohBus(InboxBus):
    def __init__(self, session: ZenohSession, agent: str, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__(agent, session.config.stale_after_s)
        self._owner = session
        self._loop = loop
        self._prefix = session.config.prefix
        self._publisher: Any = None
        self.bad_payloads = 0

    def publish(self, state: AgentState) -> None:
        data = self._encode_own(self._owner._on_the_wire(state))
        if self._publisher is None:
            # express: send at once instead of batching; a tick waits for these samples. Block,
            # not drop, when a queue is full: with zenoh's default (drop), a router forwarding
            # eleven agents' states of one tick at once lost some (3 of 300 rounds of 7 clients,
            # 9 of 300 of 11, each costing a tick the whole wait; 0 with block, 2026-12-16).
            self._publisher = self._owner._session.declare_publisher(
                state_key(self._prefix, self.agent), express=True,
                congestion_control=zenoh.CongestionControl.BLOCK,
            )  # fmt: skip
        self._publisher.put(data)
        self._owner._deliver_local(state)

    def subscribe(self, names: Iterable[str]) -> None:
        """Only these neighbours' states reach this agent (one zenoh key each)."""
        for name in names:
            self._inbox.subscribed.add(check_agent_name(name))
            self._owner._listen(name, self)

    @property
    def zenoh(self) -> zenoh.Session:
        """The zenoh session itself, for the bus's other channels (`gcs.bus.operator_channel`)."""
        return self._session

    def close(self) -> None:
        self._owner._unlisten(self)
        if self._publisher is not None:
            self._publisher.undeclare()
            self._publisher = None
        if self in self._owner._buses:
            self._owner._buses.remove(self)
