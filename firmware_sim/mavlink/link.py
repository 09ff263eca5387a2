"""One UDP link of a vehicle: a bound socket that answers whoever last talked to it.

Like a PX4 SITL MAVLink instance it starts by sending to a configured address and switches to the
address of the last datagram it received, so any client port works.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass

from firmware_sim.config import ImpairmentConfig
from firmware_sim.mavlink.impairments import ImpairedOutbox

log = logging.getLogger(__name__)
Address = tuple[str, int]


@dataclass
class LinkCounters:
    rx_datagrams: int = 0
    rx_messages: int = 0
    rx_bad_crc: int = 0
    rx_malformed: int = 0
    rx_other_target: int = 0
    rx_unhandled: int = 0
    handler_errors: int = 0
    tx_messages: int = 0
    tx_datagrams: int = 0
    tx_errors: int = 0

    @property
    def rx_dropped(self) -> int:
        return self.rx_bad_crc + self.rx_malformed + self.rx_other_target


class UdpLink(asyncio.DatagramProtocol):
    def __init__(
        self,
        name: str,
        local: Address,
        remote: Address,
        impairment: ImpairmentConfig,
        seed: tuple[int, ...],
        on_datagram: Callable[[UdpLink, bytes], None],
    ):
        self.name = name
        self.local = local
        self.remote = remote
        self.outbox = ImpairedOutbox(impairment, seed)
        self.counters = LinkCounters()
        self.seq = 0
        self.alive = True  # False after a simulated power loss: deaf and mute
        self._on_datagram = on_datagram
        self._transport: asyncio.DatagramTransport | None = None

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        await loop.create_datagram_endpoint(lambda: self, local_addr=self.local)

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]
        self.local = transport.get_extra_info("sockname")[:2]

    def datagram_received(self, data: bytes, addr: Address) -> None:
        if not self.alive:
            return
        self.remote = addr[:2]
        self.counters.rx_datagrams += 1
        self._on_datagram(self, data)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable when nobody listens yet: normal for UDP, not an error here.
        self.counters.tx_errors += 1
        log.debug("%s: %s", self.name, exc)

    def next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFF
        return self.seq

    def send(self, frame: bytes, now_us: int, impaired: bool = True) -> bool:
        """Send one frame now, or later if the impairments delay it; True when delayed."""
        if not self.alive or self._transport is None:
            return False
        self.counters.tx_messages += 1
        if not impaired or self.outbox.clean:
            self._sendto(frame)
            return False
        queued = self.outbox.pending_count
        for datagram in self.outbox.push(frame, now_us):
            self._sendto(datagram)
        return self.outbox.pending_count > queued

    def flush(self, now_us: int) -> None:
        if not self.outbox.pending:
            return
        for datagram in self.outbox.release(now_us):
            if self.alive:
                self._sendto(datagram)

    def _sendto(self, datagram: bytes) -> None:
        assert self._transport is not None
        try:
            self._transport.sendto(datagram, self.remote)
            self.counters.tx_datagrams += 1
        except OSError as exc:
            self.counters.tx_errors += 1
            log.debug("%s: send failed: %s", self.name, exc)

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None
