"""A user-space impairment relay between network namespaces: latency, jitter, loss.

This machine's kernel has no `tc netem`, so the impaired network is this process, in the hub
namespace every other namespace is wired to:

    python -m tools.netns_flight.relay --udp LISTEN_IP:PORT=TARGET_IP:PORT ... --tcp ... \
        --latency-ms 20 --jitter-ms 5 --loss 0.02 --seed 1 --stats-json FILE

relays until SIGTERM or SIGINT, then writes its counters to FILE. Latency and jitter are one
way: each direction of a route adds latency + U(0, jitter), so a round trip adds twice that.

UDP (datagrams): each datagram is dropped with probability `loss`, independently of the others,
or sent on after its delay, so datagrams may overtake each other, as on a real path. A route is
one vehicle link in MAVLink's pattern: the vehicle sends to LISTEN, the relay forwards to
TARGET from a socket of its own, and what TARGET answers goes back from LISTEN to the address
that last sent to LISTEN.

TCP (streams): every chunk read is written on after its delay, never before the chunk ahead of
it, so byte order holds and a late chunk holds up the ones behind it, as in TCP. TCP cannot
lose bytes: a segment lost on a real path is sent again, and what the application sees is a
delay. So here a chunk is held one retransmission delay longer with the probability that at
least one of its segments (MSS 1448 bytes) is lost. That delay is by default one round trip
plus the jitter: a fast retransmit, the loss revealed by the segments behind it, which a stream
as busy as the bus's has. A lost tail segment would wait for the tail-loss probe or the RTO
(200 ms at least on Linux): not modelled, so these stalls are the short ones.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import logging
import math
import random
import resource
import signal
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
Address = tuple[str, int]
TCP_MSS = 1448  # an Ethernet path's TCP segment: what one loss costs on a real network
READ_CHUNK = 65536
QUEUED_CHUNKS = 256  # per direction of a connection: beyond it the reader waits (back-pressure)


@dataclass(frozen=True)
class Route:
    listen: Address
    target: Address

    @classmethod
    def parse(cls, text: str) -> Route:
        """`LISTEN_IP:PORT=TARGET_IP:PORT`."""
        listen, sep, target = text.partition("=")
        if not sep:
            raise ValueError(f"{text!r}: expected LISTEN_IP:PORT=TARGET_IP:PORT")
        return cls(_address(listen), _address(target))

    def __str__(self) -> str:
        return f"{self.listen[0]}:{self.listen[1]}={self.target[0]}:{self.target[1]}"


def _address(text: str) -> Address:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"{text!r}: expected IP:PORT")
    return host, int(port)


@dataclass(frozen=True)
class Impairment:
    latency_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    tcp_retransmit_s: float | None = None  # None: one round trip plus the jitter

    def __post_init__(self) -> None:
        if self.latency_s < 0 or self.jitter_s < 0:
            raise ValueError("latency and jitter must not be negative")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError("loss is a probability in [0, 1)")

    @property
    def stall_s(self) -> float:
        if self.tcp_retransmit_s is not None:
            return self.tcp_retransmit_s
        return 2 * self.latency_s + self.jitter_s

    def delay_s(self, rng: random.Random) -> float:
        return self.latency_s + rng.uniform(0.0, self.jitter_s)

    def chunk_loss(self, size: int) -> float:
        """The probability that a chunk of `size` bytes lost at least one of its segments."""
        return 1.0 - (1.0 - self.loss) ** math.ceil(size / TCP_MSS)


@dataclass
class Direction:
    """One direction of a route: what went through and what was dropped, in all and per second."""

    packets: int = 0  # forwarded datagrams (UDP) or chunks (TCP)
    bytes: int = 0
    dropped: int = 0
    dropped_bytes: int = 0
    stalls: int = 0  # TCP: chunks held by a retransmission delay
    send_errors: int = 0  # UDP: ICMP errors (nobody listening yet)
    bytes_per_second: list[int] = field(default_factory=list)  # [k]: in second k after the relay started

    def forwarded(self, size: int, second: int) -> None:
        self.packets += 1
        self.bytes += size
        if second >= len(self.bytes_per_second):
            self.bytes_per_second.extend([0] * (second + 1 - len(self.bytes_per_second)))
        self.bytes_per_second[second] += size

    def drop(self, size: int) -> None:
        self.dropped += 1
        self.dropped_bytes += size


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, on_datagram: Callable[[bytes, Address], None], on_error: Callable[[], None]) -> None:
        self._on_datagram = on_datagram
        self._on_error = on_error

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self._on_datagram(data, addr[:2])

    def error_received(self, exc: Exception) -> None:
        self._on_error()


class UdpRoute:
    def __init__(
        self, route: Route, impairment: Impairment, seed: int, index: int, second: Callable[[], int]
    ) -> None:
        """Its random draws are seeded by `seed` and its `index` among the relay's UDP routes."""
        self.route = route
        self.impairment = impairment
        self.to_target = Direction()
        self.to_source = Direction()
        self.answers_without_source = 0  # TARGET spoke before anyone had sent to LISTEN: nowhere to go
        self._second = second
        self._rng = {d: random.Random(f"{seed}/udp/{index}/{d}") for d in ("to_target", "to_source")}
        self._source: Address | None = None
        self.bound: Address = route.listen  # where it listens: LISTEN, with port 0 the port it got
        self._listen: asyncio.DatagramTransport | None = None
        self._forward: asyncio.DatagramTransport | None = None

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        self._listen, _ = await loop.create_datagram_endpoint(
            lambda: _Datagrams(self._from_source, lambda: self._error(self.to_source)),
            local_addr=self.route.listen,
        )
        # Connected: only TARGET's answers arrive on it, from whichever local address routes there.
        self._forward, _ = await loop.create_datagram_endpoint(
            lambda: _Datagrams(self._from_target, lambda: self._error(self.to_target)),
            remote_addr=self.route.target,
        )
        self.bound = self._listen.get_extra_info("sockname")[:2]

    def close(self) -> None:
        for transport in (self._listen, self._forward):
            if transport is not None:
                transport.close()

    def stats(self) -> dict[str, Any]:
        return {"listen": list(self.route.listen), "target": list(self.route.target),
                "to_target": asdict(self.to_target), "to_source": asdict(self.to_source),
                "answers_without_source": self.answers_without_source}  # fmt: skip

    def _error(self, direction: Direction) -> None:
        direction.send_errors += 1

    def _from_source(self, data: bytes, addr: Address) -> None:
        self._source = addr
        assert self._forward is not None
        self._pass(data, self._forward, None, self.to_target, self._rng["to_target"])

    def _from_target(self, data: bytes, _addr: Address) -> None:
        if self._source is None:
            self.answers_without_source += 1
            return
        assert self._listen is not None
        self._pass(data, self._listen, self._source, self.to_source, self._rng["to_source"])

    def _pass(
        self, data: bytes, transport: asyncio.DatagramTransport, addr: Address | None,
        direction: Direction, rng: random.Random,
    ) -> None:  # fmt: skip
        if rng.random() < self.impairment.loss:
            direction.drop(len(data))
            return
        asyncio.get_running_loop().call_later(
            self.impairment.delay_s(rng), self._send, transport, data, addr, direction
        )

    def _send(
        self, transport: asyncio.DatagramTransport, data: bytes, addr: Address | None, direction: Direction
    ) -> None:
        if transport.is_closing():
            return
        transport.sendto(data, addr)
        direction.forwarded(len(data), self._second())


class TcpRoute:
    def __init__(
        self, route: Route, impairment: Impairment, seed: int, index: int, second: Callable[[], int]
    ) -> None:
        """Seeded by `seed`, its `index` among the relay's TCP routes and each connection's number."""
        self.route = route
        self.impairment = impairment
        self.to_target = Direction()
        self.to_source = Direction()
        self.connections = 0
        self.refused = 0  # accepted, but TARGET could not be reached
        self._seed, self._index = seed, index
        self._second = second
        self.bound: Address = route.listen
        self._server: asyncio.Server | None = None
        self._serving: set[asyncio.Task[None]] = set()

    async def open(self) -> None:
        self._server = await asyncio.start_server(self._serve, *self.route.listen)
        self.bound = self._server.sockets[0].getsockname()[:2]

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
        for task in list(self._serving):
            task.cancel()
        for task in list(self._serving):
            with contextlib.suppress(asyncio.CancelledError, OSError):
                await task

    def stats(self) -> dict[str, Any]:
        return {"listen": list(self.route.listen), "target": list(self.route.target),
                "to_target": asdict(self.to_target), "to_source": asdict(self.to_source),
                "connections": self.connections, "refused": self.refused}  # fmt: skip

    async def _serve(self, client_r: asyncio.StreamReader, client_w: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._serving.add(task)
        number = self.connections
        self.connections += 1
        try:
            try:
                target_r, target_w = await asyncio.open_connection(*self.route.target)
            except OSError as exc:
                self.refused += 1
                log.warning("%s: connection %d refused upstream: %s", self.route, number, exc)
                return
            try:
                seeds = (f"{self._seed}/tcp/{self._index}/{number}/{d}" for d in ("to_target", "to_source"))
                up, down = (random.Random(s) for s in seeds)
                pumps = [
                    asyncio.create_task(self._pump(client_r, target_w, self.to_target, up)),
                    asyncio.create_task(self._pump(target_r, client_w, self.to_source, down)),
                ]
                try:
                    # A reset on either side ends the connection on both.
                    await asyncio.wait(pumps, return_when=asyncio.FIRST_EXCEPTION)
                finally:
                    for p in pumps:
                        p.cancel()
                    for p in pumps:
                        with contextlib.suppress(asyncio.CancelledError, OSError):
                            await p
            finally:
                target_w.close()
        finally:
            client_w.close()
            self._serving.discard(task)

    async def _pump(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, direction: Direction,
        rng: random.Random,
    ) -> None:  # fmt: skip
        """One direction until EOF, which it passes on; a reset raises."""
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[tuple[float, bytes] | None] = asyncio.Queue(QUEUED_CHUNKS)
        delivering = asyncio.create_task(self._deliver(queue, writer, direction))
        try:
            due = 0.0
            while chunk := await reader.read(READ_CHUNK):
                delay = self.impairment.delay_s(rng)
                if rng.random() < self.impairment.chunk_loss(len(chunk)):
                    delay += self.impairment.stall_s
                    direction.stalls += 1
                due = max(due, loop.time() + delay)  # never before the chunk ahead of it
                await queue.put((due, chunk))
            await queue.put(None)
            await delivering
        finally:
            delivering.cancel()

    async def _deliver(
        self, queue: asyncio.Queue[tuple[float, bytes] | None], writer: asyncio.StreamWriter,
        direction: Direction,
    ) -> None:  # fmt: skip
        loop = asyncio.get_running_loop()
        while (item := await queue.get()) is not None:
            due, chunk = item
            await asyncio.sleep(max(0.0, due - loop.time()))
            writer.write(chunk)
            await writer.drain()
            direction.forwarded(len(chunk), self._second())
        if writer.can_write_eof():
            writer.write_eof()


class Relay:
    """Every route, opened together; `stats()` is what the CLI writes at exit."""

    def __init__(self, udp: list[Route], tcp: list[Route], impairment: Impairment, seed: int) -> None:
        self.impairment = impairment
        self.seed = seed
        self.started_unix = time.time()
        self._started = time.monotonic()
        self.udp = [UdpRoute(r, impairment, seed, i, self._second) for i, r in enumerate(udp)]
        self.tcp = [TcpRoute(r, impairment, seed, i, self._second) for i, r in enumerate(tcp)]

    def _second(self) -> int:
        return int(time.monotonic() - self._started)

    async def open(self) -> None:
        try:
            for u in self.udp:
                await u.open()
            for t in self.tcp:
                await t.open()
        except BaseException:
            await self.close()
            raise

    async def close(self) -> None:
        for u in self.udp:
            u.close()
        for t in self.tcp:
            await t.close()

    def stats(self) -> dict[str, Any]:
        imp = self.impairment
        usage = resource.getrusage(resource.RUSAGE_SELF)
        settings = {
            "latency_ms": imp.latency_s * 1e3, "jitter_ms": imp.jitter_s * 1e3, "loss": imp.loss,
            "seed": self.seed, "one_way": True, "tcp_retransmit_ms": imp.stall_s * 1e3,
            "tcp_loss": "a chunk is held one retransmission delay with its segments' loss probability",
        }  # fmt: skip
        return {
            "settings": settings,
            "started_unix": self.started_unix,
            "written_unix": time.time(),
            # Its own CPU: a relay short of it would add delay that is not the impairment's.
            "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
            "udp": {str(u.route): u.stats() for u in self.udp},
            "tcp": {str(t.route): t.stats() for t in self.tcp},
        }


async def relay_until_signalled(relay: Relay, ready_file: Path | None = None) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await relay.open()
    try:
        log.info("relaying %d UDP and %d TCP routes", len(relay.udp), len(relay.tcp))
        if ready_file is not None:
            ready_file.write_text("ready\n", encoding="utf-8")  # every route listens from now on
        await stop.wait()
    finally:
        await relay.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.netns_flight.relay", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--udp", action="append", default=[], type=Route.parse, metavar="LISTEN=TARGET")
    ap.add_argument("--tcp", action="append", default=[], type=Route.parse, metavar="LISTEN=TARGET")
    ap.add_argument("--latency-ms", type=float, default=0.0, help="one way, each direction")
    ap.add_argument("--jitter-ms", type=float, default=0.0, help="uniform, added to the latency")
    ap.add_argument("--loss", type=float, default=0.0, help="UDP: datagram loss; TCP: segment loss")
    ap.add_argument("--tcp-retransmit-ms", type=float, default=None,
                    help="TCP: a lost segment's delay (default: one round trip plus the jitter)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stats-json", type=Path, default=None, help="counters, written at exit")
    ap.add_argument("--ready-file", type=Path, default=None, help="written once every route listens")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    retransmit = None if args.tcp_retransmit_ms is None else args.tcp_retransmit_ms / 1e3
    impairment = Impairment(args.latency_ms / 1e3, args.jitter_ms / 1e3, args.loss, retransmit)
    relay = Relay(args.udp, args.tcp, impairment, args.seed)
    try:
        asyncio.run(relay_until_signalled(relay, args.ready_file))
    finally:
        if args.stats_json is not None:
            args.stats_json.write_text(json.dumps(relay.stats(), indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
