"""The impairment relay of the netns flight (tools/netns_flight/relay.py), on loopback: its latency,
its loss against a binomial bound, byte order on TCP under jitter, MAVLink's answer-to-the-last-
sender on UDP, its counters, and its CLI's stats at SIGTERM."""

from __future__ import annotations

import asyncio
import json
import math
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tools.netns_flight.relay import Impairment, Relay, Route

pytestmark = pytest.mark.timeout(60)
ANY = ("127.0.0.1", 0)


class _Inbox(asyncio.DatagramProtocol):
    """A UDP socket that keeps what it receives, with the monotonic time it arrived."""

    def __init__(self) -> None:
        self.got: list[tuple[float, bytes, tuple[str, int]]] = []
        self.transport: asyncio.DatagramTransport | None = None
        self.arrived = asyncio.Event()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.got.append((time.monotonic(), data, addr))
        self.arrived.set()

    @property
    def address(self) -> tuple[str, int]:
        assert self.transport is not None
        return self.transport.get_extra_info("sockname")[:2]


async def _inbox() -> _Inbox:
    _, proto = await asyncio.get_running_loop().create_datagram_endpoint(_Inbox, local_addr=ANY)
    return proto


async def _udp_relay(target: tuple[str, int], impairment: Impairment, seed: int = 1) -> Relay:
    relay = Relay([Route(ANY, target)], [], impairment, seed)
    await relay.open()
    return relay


async def _settle(inbox: _Inbox, count: int, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while len(inbox.got) < count and time.monotonic() < deadline:
        await asyncio.sleep(0.01)


async def _until(condition, timeout_s: float = 5.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        await asyncio.sleep(0.001)


def test_udp_adds_at_least_the_latency_each_way_and_answers_the_last_sender():
    async def main() -> None:
        target, vehicle = await _inbox(), await _inbox()
        relay = await _udp_relay(target.address, Impairment(latency_s=0.03, jitter_s=0.01))
        route = relay.udp[0]
        assert vehicle.transport is not None and target.transport is not None
        for i in range(20):
            vehicle.transport.sendto(struct.pack("!dI", time.monotonic(), i), route.bound)
            await asyncio.sleep(0.005)
        await _settle(target, 20)
        one_way = [t - struct.unpack("!dI", d)[0] for t, d, _ in target.got]
        assert len(one_way) == 20 and min(one_way) >= 0.03
        # the median, not the worst: beside the suite's other workers one datagram may wait for
        # the CPU (74.6 ms once against 70 ms), which is the machine, not the relay
        assert sorted(one_way)[10] < 0.03 + 0.01 + 0.03, one_way
        relay_side = target.got[0][2]  # the relay's own socket: the agent answers it
        sent = time.monotonic()
        target.transport.sendto(b"answer", relay_side)
        await _settle(vehicle, 1)
        assert vehicle.got[0][1] == b"answer" and vehicle.got[0][0] - sent >= 0.03
        other = await _inbox()  # a second sender on LISTEN: the answers follow it
        assert other.transport is not None
        other.transport.sendto(b"me now", route.bound)
        await _settle(target, 21)
        target.transport.sendto(b"to the other", relay_side)
        await _settle(other, 1)
        assert [d for _, d, _ in other.got] == [b"to the other"] and len(vehicle.got) == 1
        s = relay.stats()["udp"][str(route.route)]
        assert s["to_target"]["packets"] == 21 and s["to_target"]["bytes"] == 20 * 12 + 6
        assert s["to_source"]["packets"] == 2 and s["to_source"]["bytes"] == len(b"answerto the other")
        assert sum(s["to_target"]["bytes_per_second"]) == s["to_target"]["bytes"]
        await relay.close()

    asyncio.run(main())


def test_udp_loss_is_within_a_binomial_bound_and_the_counters_add_up():
    n, p = 2000, 0.05

    async def main() -> None:
        target, vehicle = await _inbox(), await _inbox()
        relay = await _udp_relay(target.address, Impairment(loss=p), seed=7)
        assert vehicle.transport is not None
        d = relay.udp[0].to_target
        for i in range(n):
            vehicle.transport.sendto(struct.pack("!I", i) + bytes(60), relay.udp[0].bound)
            if i % 50 == 49:  # loopback's socket buffers must not be the loss: the relay takes each burst
                await _until(lambda i=i: d.packets + d.dropped > i)
        await _settle(target, d.packets)
        lost = n - len(target.got)
        assert lost == d.dropped and d.packets == len(target.got) and d.bytes == 64 * len(target.got)
        assert d.dropped_bytes == 64 * lost
        assert abs(lost - n * p) <= 4 * math.sqrt(n * p * (1 - p)), lost  # 4 sigma: ~1 in 16,000
        await relay.close()
        return {struct.unpack("!I", data[:4])[0] for _, data, _ in target.got}

    first = asyncio.run(main())
    assert first == asyncio.run(main())  # seeded: the same datagrams lost again


def test_tcp_keeps_byte_order_under_jitter_and_stalls_and_counts_bytes():
    chunks = [struct.pack("!I", i) * 64 for i in range(300)]

    async def main() -> None:
        received = bytearray()
        done = asyncio.Event()

        async def sink(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            while data := await r.read(65536):
                received.extend(data)
            w.write(b"bye")
            await w.drain()
            w.close()
            done.set()

        server = await asyncio.start_server(sink, *ANY)
        target = server.sockets[0].getsockname()[:2]
        # Jitter larger than the spacing of the chunks: without ordering they would overtake.
        relay = Relay([], [Route(ANY, target)], Impairment(0.002, 0.02, loss=0.05), seed=3)
        await relay.open()
        reader, writer = await asyncio.open_connection(*relay.tcp[0].bound)
        started = time.monotonic()
        for c in chunks:
            writer.write(c)
            await writer.drain()
            await asyncio.sleep(0.001)
        writer.write_eof()
        assert await asyncio.wait_for(reader.read(), 5.0) == b"bye"  # the half-close passed on, back
        await asyncio.wait_for(done.wait(), 5.0)
        assert bytes(received) == b"".join(chunks)
        route = relay.tcp[0]
        assert route.to_target.bytes == 256 * 300 and route.to_source.bytes == 3
        assert route.connections == 1 and route.refused == 0
        assert route.to_target.stalls > 0  # 5 % of single-segment chunks
        assert time.monotonic() - started >= 0.002
        writer.close()
        await relay.close()
        server.close()

    asyncio.run(main())


def test_tcp_adds_at_least_the_latency_each_way():
    async def main() -> None:
        async def echo(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            while data := await r.read(65536):
                w.write(data)
                await w.drain()
            w.close()

        server = await asyncio.start_server(echo, *ANY)
        relay = Relay([], [Route(ANY, server.sockets[0].getsockname()[:2])], Impairment(0.025, 0.005), 1)
        await relay.open()
        reader, writer = await asyncio.open_connection(*relay.tcp[0].bound)
        rtts = []
        for _ in range(5):
            sent = time.monotonic()
            writer.write(b"ping")
            await reader.readexactly(4)
            rtts.append(time.monotonic() - sent)
        assert min(rtts) >= 2 * 0.025 and max(rtts) < 2 * 0.03 + 0.05
        writer.close()
        await relay.close()
        server.close()

    asyncio.run(main())


def test_the_cli_writes_its_counters_at_sigterm(tmp_path: Path):
    target = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target.bind(ANY)
    target.settimeout(5.0)
    target_port = target.getsockname()[1]
    with socket.socket() as probe:  # a free port for the relay to listen on
        probe.bind(ANY)
        port = probe.getsockname()[1]
    stats, ready = tmp_path / "stats.json", tmp_path / "ready"
    cmd = [sys.executable, "-m", "tools.netns_flight.relay", "--udp",
           f"127.0.0.1:{port}=127.0.0.1:{target_port}", "--latency-ms", "5", "--seed", "2",
           "--stats-json", str(stats), "--ready-file", str(ready)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20
        while not ready.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert ready.exists(), proc.stderr.read() if proc.stderr else ""
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
            for _ in range(3):
                vehicle.sendto(b"heartbeat", ("127.0.0.1", port))
                target.recvfrom(100)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
        target.close()
    assert proc.returncode == 0
    s = json.loads(stats.read_text())
    route = s["udp"][f"127.0.0.1:{port}=127.0.0.1:{target_port}"]
    assert route["to_target"]["packets"] == 3 and route["to_target"]["bytes"] == 27
    assert s["settings"]["latency_ms"] == 5.0 and s["settings"]["seed"] == 2
