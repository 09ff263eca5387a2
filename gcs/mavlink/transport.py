"""Datagram links, one per vehicle: the small `Link` Protocol and its asyncio UDP implementation.

URLs as MAVSDK spells them:
- `udpin://0.0.0.0:14540`: bind there and reply to whoever sent last (PX4 SITL: instance i
  sends its offboard link to 14540+i).
- `udpout://host:port` or `udp://host:port`: send to a known address from an ephemeral port.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol
from urllib.parse import SplitResult, urlsplit

log = logging.getLogger(__name__)

# A receiver may return False for a datagram it refused (no MAVLink in it, unsigned on a signed
# link): a udpin link then does not start answering its sender, so one forged datagram cannot
# turn the vehicle's setpoints to whoever sent it.
Receiver = Callable[[bytes], bool | None]
PX4_SITL_API_BASE_PORT = 14540


def px4_sitl_url(instance: int, host: str = "0.0.0.0") -> str:
    """Where PX4 SITL instance i (sysid i+1) sends its offboard/API link."""
    return f"udpin://{host}:{PX4_SITL_API_BASE_PORT + instance}"


class Link(Protocol):
    """Moves whole datagrams; knows nothing of MAVLink. Tests substitute `FakeLink`."""

    def send(self, data: bytes) -> None: ...

    def set_receiver(self, receiver: Receiver | None) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class LinkUrl:
    mode: Literal["in", "out"]
    host: str
    port: int

    @classmethod
    def parse(cls, url: str) -> LinkUrl:
        """Raises ValueError naming the URL and what is wrong with it."""
        parts = urlsplit(url)
        modes = {"udpin": "in", "udpout": "out", "udp": "out"}
        if parts.scheme not in modes or not parts.hostname:
            raise ValueError(f"bad link URL {url!r}: expected {_URL_FORMS}")
        port = _port(url, parts)
        if port == 0 and modes[parts.scheme] == "out":
            raise ValueError(f"bad link URL {url!r}: cannot send to port 0")
        return cls(modes[parts.scheme], parts.hostname, port)  # type: ignore[arg-type]


_URL_FORMS = "udpin://HOST:PORT, udpout://HOST:PORT or udp://HOST:PORT"


def _port(url: str, parts: SplitResult) -> int:
    """The port of `url`; urlsplit's own errors name no URL, so they are put in words here."""
    try:
        port = parts.port
    except ValueError:  # not a number, or out of range
        port = None
    if port is not None:
        return port
    host_port = parts.netloc.rpartition("@")[2]
    text = host_port.rpartition("]")[2].partition(":")[2]  # after the host (IPv6 in brackets)
    if not text:
        raise ValueError(f"bad link URL {url!r}: no port; expected {_URL_FORMS}")
    if not (text.isascii() and text.isdigit()):
        raise ValueError(f"bad link URL {url!r}: port {text!r} is not a number")
    raise ValueError(f"bad link URL {url!r}: port {text} out of range (0..65535)")


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, link: UdpLink) -> None:
        self._link = link

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self._link._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable on loopback when the vehicle is not up yet: not fatal.
        log.debug("udp error on %s: %s", self._link.url, exc)


class UdpLink:
    """One UDP socket for one vehicle. Open with `await UdpLink.open(url)`; close when done."""

    def __init__(self, url: str) -> None:
        self.url = url
        self._target = LinkUrl.parse(url)
        self._transport: asyncio.DatagramTransport | None = None
        self._receiver: Receiver | None = None
        self._peer: tuple[str, int] | None = None
        if self._target.mode == "out":
            self._peer = (self._target.host, self._target.port)
        self.unsent_no_peer = 0  # udpin sends before the vehicle was heard from
        self.refused = 0  # datagrams the receiver refused: they did not move the peer

    @classmethod
    async def open(cls, url: str) -> UdpLink:
        link = cls(url)
        loop = asyncio.get_running_loop()
        local = (link._target.host, link._target.port) if link._target.mode == "in" else None
        if local is None:
            local = ("127.0.0.1" if link._target.host in ("127.0.0.1", "localhost") else "0.0.0.0", 0)
        link._transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(link), local_addr=local)
        log.debug("link %s open on %s", url, link.local_address)
        return link

    @property
    def local_address(self) -> tuple[str, int]:
        assert self._transport is not None, "link not open"
        return self._transport.get_extra_info("sockname")[:2]

    @property
    def peer(self) -> tuple[str, int] | None:
        return self._peer

    def set_receiver(self, receiver: Receiver | None) -> None:
        self._receiver = receiver

    def send(self, data: bytes) -> None:
        if self._transport is None or self._transport.is_closing():
            return
        if self._peer is None:
            self.unsent_no_peer += 1
            return
        self._transport.sendto(data, self._peer)

    def pause_reading(self) -> None:
        """Stop reading the socket: the kernel buffers what comes, as far as its buffer goes, and
        it is read, oldest first, after `resume_reading` (tests: a stalled ground station)."""
        if self._transport is not None:
            self._transport.pause_reading()  # type: ignore[attr-defined]

    def resume_reading(self) -> None:
        if self._transport is not None:
            self._transport.resume_reading()  # type: ignore[attr-defined]

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def _on_datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        before = self._peer
        if self._target.mode == "in":
            self._peer = addr[:2]  # PX4 convention: answer whoever talked to us last...
        if self._receiver is not None and self._receiver(data) is False:
            self._peer = before  # ...unless what it said was refused
            self.refused += 1
