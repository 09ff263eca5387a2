"""A zenoh router: where agents on other machines meet (`gcs router`, or in-process).

Agents connect to it in client mode (`BusConfig(mode="client", listen=(), connect=(router,))`):
a router always routes to and from its clients. Peers would not do: in zenoh's default
peer-to-peer routing a router passes data between two peers only when gossip tells it they
cannot reach each other, and gossip is off here (zenoh 1.10: two listen-less peers connected
to this router never heard each other).

Like every session of this project it scouts nothing (no multicast, no gossip): it is found
only at the endpoints it is told to listen on. Its admin space is on, read-only, because that
is where zenoh says which locators it actually bound (port 0 becomes a real port, 0.0.0.0 the
machine's addresses); anyone connected may read it, as they may read the bus itself.
"""

from __future__ import annotations

import json
import logging
import re
import signal
import threading
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

import zenoh

from gcs.bus.zenoh_bus import BusConfig

log = logging.getLogger(__name__)

DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"  # zenoh's own default port, this machine only
_ADMIN_QUERY_TIMEOUT_S = 2.0
_READ_ONLY = {"read": True, "write": False}
_RUST_SOURCE = re.compile(r" at \S+\.rs:\d+\.?")  # where in zenoh's sources: no help to a user


class RouterError(RuntimeError):
    """The router could not start (a bad endpoint, a port already taken); says which and why."""


class ZenohRouter:
    """`with ZenohRouter(listen=[...]) as router:` routes until the block ends.

    `endpoints` are the locators it really listens on (from port 0, the port it got); `zid` is
    its zenoh id, which its clients see in their `session.info.routers_zid()`.
    """

    def __init__(
        self, listen: Sequence[str] = (DEFAULT_ROUTER_ENDPOINT,), config_file: Path | None = None
    ) -> None:
        if not listen:
            raise ValueError("a zenoh router needs at least one endpoint to listen on")
        self.listen = tuple(listen)
        self.config_file = config_file
        self._session: zenoh.Session | None = None
        self._endpoints: tuple[str, ...] = ()

    def open(self) -> ZenohRouter:
        try:
            config = BusConfig(
                mode="router", listen=self.listen, connect=(), config_file=self.config_file
            ).zenoh_config()
            config.insert_json5("adminspace", json.dumps({"enabled": True, "permissions": _READ_ONLY}))
            self._session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise RouterError(
                f"cannot start a zenoh router listening on {', '.join(self.listen)}: {_reason(exc)}"
            ) from exc
        try:
            self._endpoints = self._bound_locators()
        except BaseException:
            self.close()
            raise
        log.info("zenoh router %s listening on %s", self.zid, ", ".join(self._endpoints))
        return self

    @property
    def session(self) -> zenoh.Session:
        """The router's own session: a supervisor in this process may put and subscribe on it."""
        if self._session is None:
            raise RuntimeError("the zenoh router is not open")
        return self._session

    @property
    def zid(self) -> str:
        return str(self.session.zid())

    @property
    def endpoints(self) -> tuple[str, ...]:
        if self._session is None:
            raise RuntimeError("the zenoh router is not open")
        return self._endpoints

    def close(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None
            log.info("zenoh router closed")

    def __enter__(self) -> ZenohRouter:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _bound_locators(self) -> tuple[str, ...]:
        """What zenoh bound, from its admin space; the configured endpoints if it does not say."""
        key = f"@/{self.zid}/router"
        for reply in self.session.get(key, timeout=_ADMIN_QUERY_TIMEOUT_S):
            if reply.ok is not None:
                locators = json.loads(reply.ok.payload.to_string()).get("locators")
                if locators:
                    return tuple(locators)
        log.warning("zenoh router %s did not say which locators it bound; assuming %s", self.zid, self.listen)
        return self.listen


def _reason(exc: zenoh.ZError) -> str:
    return _RUST_SOURCE.sub("", str(exc))


def run_router(listen: Sequence[str], config_file: Path | None = None) -> None:
    """`gcs router`: route until SIGINT or SIGTERM, then close cleanly; `config_file`: zenoh's
    own configuration under ours (TLS, authentication, access control)."""
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        log.info("%s: closing the zenoh router", signal.Signals(signum).name)
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with ZenohRouter(listen, config_file):
            # A timed wait: the signal handler runs on the main thread between waits, whatever
            # zenoh's own threads are doing.
            while not stop.wait(timeout=0.5):
                pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
