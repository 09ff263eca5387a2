"""One UDP link of a vehicle: a bound socket that answers whoever last talked to it.

Like a PX4 SITL MAVLink instance it starts by sending to a configured address and switches to the
address of the last datagram it received, so any client port works. Both ways pass through the
link's seeded impairments (`impairments.py`): what it sends through its outbox, what it receives
through its inbox, each released on simulated time.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass

from firmware_sim.clock.sim_clock import SimClock
from firmware_sim.mavlink.impairments import ImpairedQueue
from mavframe.signing import SigningGate

log = logging.getLogger(__name__)
Address = tuple[str, int]
Arrival = tuple[bytes, Address]  # a received datagram and who sent it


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
        *,
        outbox: ImpairedQueue[bytes],
        inbox: ImpairedQueue[Arrival],
        clock: SimClock,
        on_datagram: Callable[[UdpLink, bytes], None],
        wake: Callable[[], None],
        rx_exempt: Callable[[bytes], bool] | None = None,
        signing: SigningGate | None = None,
    ):
        """`on_datagram` gets every datagram as the vehicle receives it (after the inbox's
        delay); `wake` is called when a datagram waits in the inbox to be released sooner than
        anything it held, which the fleet's loop may not have planned for; `rx_exempt` picks
        the datagrams that skip the inbox (the lockstep clock's TIMESYNC answers); `signing`:
        every frame sent signed, and only frames it accepts received (the rest counted there)."""
        self.name = name
        self.local = local
        self.remote = remote
        self.outbox = outbox
        self.inbox = inbox
        self.counters = LinkCounters()
        self.seq = 0
        self.alive = True  # False after a simulated power loss: deaf and mute
        self._clock = clock
        self._on_datagram = on_datagram
        self._wake = wake
        self._rx_exempt = rx_exempt
        self.signing = signing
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
        if self.inbox.clean or (self._rx_exempt is not None and self._rx_exempt(data)):
            self._deliver(data, addr)
            return
        before = self.inbox.next_release_us
        for arrival in self.inbox.push((data, addr), self._clock.now_us):
            self._deliver(*arrival)
        if self.inbox.next_release_us < before:
            self._wake()

    def deliver_due(self, now_us: int) -> None:
        """Hand on the received datagrams whose impairment delay is over."""
        if not self.inbox.pending:
            return
        for data, addr in self.inbox.release(now_us):
            if self.alive:
                self._deliver(data, addr)

    def _deliver(self, data: bytes, addr: Address) -> None:
        if self.signing is not None:
            accepted = self.signing.inbound(data)
            if accepted is None:  # nothing signed with the key: it must not move the reply address
                return
            data = accepted
        # A datagram lost on the way never arrived: only delivered ones move the reply address.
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
        """Send one frame now, or later if the impairments delay it; True when it waits to be
        released sooner than anything the outbox held (the fleet's loop must look then)."""
        if not self.alive or self._transport is None:
            return False
        if self.signing is not None:
            frame = self.signing.outbound(frame)
        self.counters.tx_messages += 1
        if not impaired or self.outbox.clean:
            self._sendto(frame)
            return False
        before = self.outbox.next_release_us
        for datagram in self.outbox.push(frame, now_us):
            self._sendto(datagram)
        return self.outbox.next_release_us < before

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
