"""Operator commands over zenoh: a queryable per flight, and the `gcs ctl` side that asks it.

The key is `<prefix>/ctl/<mission>`; a query's payload is the command (`hold`, `resume`,
`land`, `abort`), its one reply the flight's acknowledgement as JSON (`gcs.flight.operator.Ack`).
The queryable's callback runs on a zenoh thread: it hands the command to the loop's inbox and
waits (bounded) for the loop to have applied it, so the reply says what the flight did.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any, Protocol

import zenoh

from gcs.bus.payload import check_agent_name
from gcs.bus.zenoh_bus import BusConfig, ZenohSession

log = logging.getLogger(__name__)
DECLARATIONS_S = 0.3  # a newly met peer's queryables reach us within this (loopback, 2 cores)
ANSWER_WITHIN_S = 5.0  # the loop applies a command within a period; a stalled one says so


def command_key(prefix: str, mission: str) -> str:
    return f"{prefix}/ctl/{check_agent_name(mission)}"


class Inbox(Protocol):
    """`gcs.flight.operator.OperatorInbox`: `submit` returns what the loop answers (`done`, `ack`)."""

    def submit(self, text: str) -> Any: ...


class CommandServer:
    def __init__(self, session: ZenohSession, mission: str, inbox: Inbox) -> None:
        self.key = command_key(session.config.prefix, mission)
        self._inbox = inbox
        self._queryable = session.zenoh.declare_queryable(self.key, self._on_query)
        log.info("operator commands on %s (gcs ctl)", self.key)

    def _on_query(self, query: Any) -> None:
        text = query.payload.to_string() if query.payload is not None else ""
        pending = self._inbox.submit(text)
        if pending.done.wait(ANSWER_WITHIN_S) and pending.ack is not None:
            reply = pending.ack.as_dict()
        else:
            reply = {"command": text, "accepted": False, "detail": "the flight did not answer in time"}
        query.reply(self.key, json.dumps(reply))

    def close(self) -> None:
        self._queryable.undeclare()


def send_command(
    config: BusConfig, mission: str, command: str, timeout_s: float = 10.0
) -> dict[str, Any] | None:
    """Ask the flight of `mission` reachable through `config`; its reply, or None if none came."""
    session = zenoh.open(config.zenoh_config())
    try:
        # A query sent before the session has met the flight's peer, and learnt its queryable,
        # reaches nobody: wait for the peer, then for its declarations.
        # ... a peer (`gcs fly`), or the router a distributed flight's supervisor is met at
        def met() -> bool:
            return bool(list(session.info.peers_zid()) or list(session.info.routers_zid()))

        deadline = time.monotonic() + timeout_s
        while not met() and time.monotonic() < deadline:
            time.sleep(0.02)
        if not met():
            return None
        time.sleep(DECLARATIONS_S)
        for reply in session.get(command_key(config.prefix, mission), payload=command, timeout=timeout_s):
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_string())
        return None
    finally:
        session.close()
