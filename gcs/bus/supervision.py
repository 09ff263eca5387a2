"""The supervisor's channels to agent processes (`gcs fly --distributed`, `gcs agent`).

Keys, beside the agents' states (`<prefix>/agent/<name>/state`):
- `<prefix>/agent/<name>/status`: the agent's phase, pre-flight verdict and flight clock, put
  by the agent a few times a second and at every change (JSON, `AgentStatus`);
- `<prefix>/agent/<name>/order`: the agent's queryable. A query's payload is an order as JSON
  (`{"order": "arm"}`, `{"order": "go", "start_s": ...}`, `land`, `abort`, `hold`, `resume`,
  `ping`; in lockstep arm carries `at_s`, and `as_of` orders carry `as_of_s`); its one reply
  is the agent's acknowledgement (`OrderAck`). The supervisor asks every
  agent at once with one query on `<prefix>/agent/*/order` and collects the replies.

The queryable's callback runs on a zenoh thread: it hands the order to the agent (a thread-safe
handler) and replies with what the handler says.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import socket
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

from gcs.bus.payload import check_agent_name
from gcs.bus.zenoh_bus import ZenohSession

log = logging.getLogger(__name__)
# as_of: lockstep's "heard everyone through as_of_s, nothing decided yet" (gcs.flight.agreed_instants)
ORDERS = ("ping", "arm", "go", "as_of", "hold", "resume", "land", "abort")


def status_key(prefix: str, name: str) -> str:
    return f"{prefix}/agent/{check_agent_name(name)}/status"


def alive_key(prefix: str, name: str, pid: str = "*", host: str = "*") -> str:
    """Where an agent's liveliness token says it flies `name`, and which process it is."""
    return f"{prefix}/agent/{check_agent_name(name)}/alive/{pid}/{host}"


def who_flies(session: Any, prefix: str, name: str, timeout_s: float) -> str | None:
    """The agent alive for `name` ("pid N on HOST"), from its liveliness token; None: nobody.
    Asks no agent anything, so that only the supervisor need be allowed to query order keys."""
    for reply in session.liveliness().get(alive_key(prefix, name), timeout=timeout_s):
        if reply.ok is not None:
            pid, host = str(reply.ok.key_expr).split("/")[-2:]
            return f"pid {pid} on {host}"
    return None


def order_key(prefix: str, name: str) -> str:
    return f"{prefix}/agent/{check_agent_name(name)}/order"


@dataclass(frozen=True)
class AgentStatus:
    aircraft: str
    t_s: float  # the agent's flight clock (lockstep: the fleet's simulated time)
    phase: str
    gate: str  # the agent's own pre-flight checks: waiting, open, closed (or off)
    failures: tuple[str, ...] = ()
    error: str | None = None
    mission_start_s: float | None = None
    pid: int = 0
    host: str = ""
    link_quality: float | None = None  # its MAVLink link's (gcs.vehicle.link_quality)
    guard_ticks: int = 0  # ticks its separation guard changed its command
    phase_since_s: float | None = None  # when `phase` began, on the agent's flight clock
    gate_since_s: float | None = None  # when `gate` took its value
    formation_error_m: float | None = None  # a cluster leader's, at its latest tick (gcs.flight.live_error)
    velocity_error_m_s: float | None = None  # a follower's, against its cluster leader

    def encode(self) -> bytes:
        return json.dumps(asdict(self)).encode()

    @classmethod
    def decode(cls, data: bytes) -> AgentStatus:
        obj = json.loads(data)
        obj["failures"] = tuple(obj.get("failures", ()))
        return cls(**obj)


@dataclass(frozen=True)
class OrderAck:
    aircraft: str
    order: str
    accepted: bool
    detail: str = ""
    pid: int = 0
    host: str = ""

    def encode(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def decode(cls, data: bytes) -> OrderAck:
        return cls(**json.loads(data))


class OrderServer:
    """An agent's side: its order queryable and its status publisher."""

    def __init__(
        self, session: ZenohSession, name: str, handler: Callable[[dict[str, Any]], OrderAck]
    ) -> None:
        prefix = session.config.prefix
        self.key = order_key(prefix, name)
        self._handler = handler
        self._queryable = session.zenoh.declare_queryable(self.key, self._on_query)
        self._publisher = session.zenoh.declare_publisher(status_key(prefix, name))
        host = re.sub(r"[^A-Za-z0-9.-]", "-", socket.gethostname()) or "host"  # a key chunk
        alive = alive_key(prefix, name, str(os.getpid()), host)
        self._alive = session.zenoh.liveliness().declare_token(alive)

    def _on_query(self, query: Any) -> None:
        text = query.payload.to_string() if query.payload is not None else ""
        try:
            order = json.loads(text)
            if not isinstance(order, dict) or order.get("order") not in ORDERS:
                raise ValueError(f"not an order: {text!r}")
            ack = self._handler(order)
        except (ValueError, TypeError) as exc:
            ack = OrderAck("?", str(text)[:40], False, str(exc))
        query.reply(self.key, ack.encode())

    def publish(self, status: AgentStatus) -> None:
        self._publisher.put(status.encode())

    def close(self) -> None:
        self._queryable.undeclare()
        self._publisher.undeclare()
        self._alive.undeclare()


def ask_all(session: Any, prefix: str, order: dict[str, Any], timeout_s: float) -> dict[str, OrderAck]:
    """One query to every agent's order queryable; their acknowledgements by aircraft (blocking:
    call from a thread). `session`: a zenoh session."""
    out: dict[str, OrderAck] = {}
    for reply in session.get(f"{prefix}/agent/*/order", payload=json.dumps(order), timeout=timeout_s):
        if reply.ok is None:
            continue
        try:
            ack = OrderAck.decode(reply.ok.payload.to_bytes())
        except (ValueError, TypeError) as exc:
            log.warning("bad order reply on %s: %s", reply.ok.key_expr, exc)
            continue
        out[ack.aircraft] = ack
    return out


def ask_one(session: Any, prefix: str, name: str, order: dict[str, Any], timeout_s: float) -> OrderAck | None:
    """One agent's acknowledgement of `order`, or None if no agent for `name` answered."""
    for reply in session.get(order_key(prefix, name), payload=json.dumps(order), timeout=timeout_s):
        if reply.ok is not None:
            with contextlib.suppress(ValueError, TypeError):
                return OrderAck.decode(reply.ok.payload.to_bytes())
    return None


@dataclass
class StatusBoard:
    """The supervisor's side: every agent's latest status (written on zenoh's thread)."""

    statuses: dict[str, AgentStatus] = field(default_factory=dict)
    bad: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _subscriber: Any = None

    def listen(self, session: Any, prefix: str) -> StatusBoard:
        self._subscriber = session.declare_subscriber(f"{prefix}/agent/*/status", self._on_sample)
        return self

    def _on_sample(self, sample: Any) -> None:
        try:
            status = AgentStatus.decode(sample.payload.to_bytes())
        except (ValueError, TypeError, KeyError):
            self.bad += 1
            return
        with self._lock:
            self.statuses[status.aircraft] = status

    def snapshot(self) -> dict[str, AgentStatus]:
        with self._lock:
            return dict(self.statuses)

    def close(self) -> None:
        if self._subscriber is not None:
            self._subscriber.undeclare()
