"""The serial link over pseudo-terminals: a pty pair stands for the wire from a companion
computer to its autopilot, and a bridge in the test relays between the pty and the mock fleet's
UDP port, as mavlink-router does between a serial autopilot and the network."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import os
import random
import tty
from collections import deque
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

import gcs.flight.session
from gcs.autopilot.mock import mission_fleet
from gcs.cli import app
from gcs.clock import SimClock
from gcs.flight.free_ports import free_port_run
from gcs.flight.plan import flight_plan
from gcs.flight.runner import FlyOptions, fly
from gcs.mavlink._dialect import mav
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.codec import Encoder
from gcs.mavlink.links import check_link_url, open_link
from gcs.mavlink.serial_link import SerialLink, SerialUrl
from gcs.mavlink.stream_framing import MavlinkFrameSplitter
from gcs.mavlink.transport import UdpLink
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml

pytestmark = pytest.mark.timeout(60)

# A console's text on the wire (PX4's NSH shares some ports): no MAVLink start byte in it, so
# it is dropped at once; the splitter's handling of false starts is tested byte by byte.
CONSOLE_NOISE = b"\r\nnsh> "


@contextlib.contextmanager
def pty_pair() -> Iterator[tuple[int, str]]:
    """The master's fd, and the slave's path: the "serial device". The slave stays open here
    too, or the master would read EIO before the link opens it."""
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    try:
        yield master, os.ttyname(slave)
    finally:
        os.close(master)
        os.close(slave)


class CompanionBridge(asyncio.DatagramProtocol):
    """The autopilot's UDP link on one side, the serial wire (the pty master) on the other.

    Towards the wire, every datagram is cut at seeded random points and written a piece per
    loop turn with console noise in between, so the link's reads end mid-frame. From the wire,
    the byte stream is cut into frames by pymavlink's own parser (not the code under test) and
    sent on one per datagram, as the mock fleet expects.
    """

    def __init__(self, master: int, autopilot: tuple[str, int], seed: int) -> None:
        self._master = master
        self._autopilot = autopilot
        self._rng = random.Random(seed)
        self._to_wire: deque[bytes] = deque()
        self._pumping = False
        self._parser = mav.MAVLink(None)
        self._parser.robust_parsing = True
        self._transport: asyncio.DatagramTransport | None = None
        self.datagrams_down = 0
        self.frames_up = 0

    @classmethod
    async def start(
        cls, master: int, listen_port: int, autopilot: tuple[str, int], seed: int
    ) -> CompanionBridge:
        bridge = cls(master, autopilot, seed)
        loop = asyncio.get_running_loop()
        await loop.create_datagram_endpoint(lambda: bridge, local_addr=("127.0.0.1", listen_port))
        loop.add_reader(master, bridge._from_wire)
        return bridge

    def close(self) -> None:
        self._to_wire.clear()  # a pump already scheduled finds nothing to write to a closed pty
        asyncio.get_running_loop().remove_reader(self._master)
        if self._transport is not None:
            self._transport.close()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self._autopilot = addr  # answer whoever talks, as PX4 does
        self.datagrams_down += 1
        cuts = sorted(self._rng.sample(range(1, len(data)), min(2, len(data) - 1)))
        self._to_wire.extend(data[a:b] for a, b in itertools.pairwise([0, *cuts, len(data)]))
        if self._rng.random() < 0.2:
            self._to_wire.append(CONSOLE_NOISE)
        if not self._pumping:
            self._pumping = True
            asyncio.get_running_loop().call_soon(self._pump)

    def _pump(self) -> None:
        if not self._to_wire:
            self._pumping = False
            return
        piece = self._to_wire.popleft()
        try:
            written = os.write(self._master, piece)
        except BlockingIOError:
            written = 0
        if written < len(piece):
            self._to_wire.appendleft(piece[written:])
        if self._to_wire:
            asyncio.get_running_loop().call_soon(self._pump)
        else:
            self._pumping = False

    def _from_wire(self) -> None:
        try:
            chunk = os.read(self._master, 4096)
        except BlockingIOError:
            return
        for msg in self._parser.parse_buffer(chunk) or []:
            if msg.get_type() != "BAD_DATA" and self._transport is not None:
                self.frames_up += 1
                self._transport.sendto(bytes(msg.get_msgbuf()), self._autopilot)


@pytest.fixture
def frames_left_pending(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """How often a read ended mid-frame (the splitter held bytes back after a feed)."""
    counts = [0]
    feed = MavlinkFrameSplitter.feed

    def spy(self: MavlinkFrameSplitter, data: bytes) -> list[bytes]:
        frames = feed(self, data)
        counts[0] += self.pending_bytes > 0
        return frames

    monkeypatch.setattr(MavlinkFrameSplitter, "feed", spy)
    return counts


def test_a_formation_flies_from_take_off_to_landing_over_serial_links(tmp_path, frames_left_pending):
    path = tmp_path / "pair.toml"
    path.write_text(generate_mission_toml(clusters=1, followers=0))  # l0 and l1
    mission = load_mission(str(path))
    n = len(mission.agent_names)
    api, fleet_ports = free_port_run(n), free_port_run(n)

    async def scenario():  # type: ignore[no-untyped-def]
        with contextlib.ExitStack() as ptys:
            wires = [ptys.enter_context(pty_pair()) for _ in range(n)]
            bridges = [
                await CompanionBridge.start(master, api + i, ("127.0.0.1", fleet_ports + i), seed=i)
                for i, (master, _) in enumerate(wires)
            ]
            try:
                fleet = mission_fleet(mission, flight_plan(mission), True, api, fleet_ports, False, seed=1)
                async with fleet:
                    urls = tuple(f"serial://{device}:921600" for _, device in wires)
                    result = await fly(
                        FlyOptions(mission, duration_s=1.0, connect=urls, discovery_timeout_s=5.0)
                    )
                    truth = [fleet.truth(i) for i in range(n)]
            finally:
                for bridge in bridges:
                    bridge.close()
        return result, truth, bridges

    result, truth, bridges = asyncio.run(scenario())
    assert result.phases == {"l0": "done", "l1": "done"}
    assert result.trace is not None and result.trace.t_s[-1] >= 0.99
    assert all(not t.armed and t.landed for t in truth)
    for name, counts in result.messages.items():
        # Every frame the autopilot sent came through, none lost, garbled or split wrongly.
        assert counts["received"] > 500 and counts["lost"] == 0, (name, counts)
    assert all(b.datagrams_down > 500 and b.frames_up > 100 for b in bridges)
    assert frames_left_pending[0] > 100  # reads did end mid-frame: the splitter was exercised


def test_frames_cross_a_pty_both_ways_cut_anywhere():
    async def main():  # type: ignore[no-untyped-def]
        with pty_pair() as (master, device):
            link = await SerialLink.open(f"serial://{device}:57600")
            got: list[bytes] = []
            link.set_receiver(got.append)
            encoder = Encoder(1, 1)
            frames = [encoder.heartbeat() for _ in range(20)]
            wire = b"".join(CONSOLE_NOISE + f for f in frames)
            for i in range(0, len(wire), 5):
                os.write(master, wire[i : i + 5])
                await asyncio.sleep(0)
            async with asyncio.timeout(2):
                while len(got) < len(frames):
                    await asyncio.sleep(0.001)
            assert got == frames and link.bytes_skipped == 20 * len(CONSOLE_NOISE)
            link.send(frames[0])
            async with asyncio.timeout(2):
                while (echo := _read_some(master)) == b"":
                    await asyncio.sleep(0.001)
            assert echo == frames[0]
            link.close()
            link.close()  # closing twice is harmless
            link.send(frames[0])  # and sending after close is dropped quietly

    asyncio.run(main())


def test_a_port_that_cannot_keep_up_drops_whole_frames_and_the_stream_stays_aligned():
    async def main():  # type: ignore[no-untyped-def]
        with pty_pair() as (master, device):
            link = await SerialLink.open(f"serial://{device}:57600")
            encoder = Encoder(1, 1)
            sent = [encoder.heartbeat() for _ in range(20_000)]  # far more than the pty holds
            for frame in sent:
                link.send(frame)
            assert link.frames_dropped > 0
            splitter, arrived = MavlinkFrameSplitter(), []
            async with asyncio.timeout(5):
                while len(arrived) < len(sent) - link.frames_dropped:
                    arrived += splitter.feed(_read_some(master))
                    await asyncio.sleep(0)  # the link writes its backlog as the pty drains
            link.close()
            assert splitter.skipped_bytes == 0 and splitter.pending_bytes == 0
            seqs = [frame[4] for frame in arrived]
            assert seqs[:100] == [s % 256 for s in range(100)]  # the first ones, in order

    asyncio.run(main())


def _read_some(fd: int) -> bytes:
    try:
        return os.read(fd, 4096)
    except BlockingIOError:
        return b""


def test_a_vanished_device_stops_the_reading_once_without_spinning(caplog):
    async def main():  # type: ignore[no-untyped-def]
        master, slave = os.openpty()
        device = os.ttyname(slave)
        link = await SerialLink.open(f"serial://{device}:115200")
        os.close(slave)
        os.close(master)  # the other end is gone: the slave reads EIO from now on
        async with asyncio.timeout(2):
            while link.read_error is None:
                await asyncio.sleep(0.001)
        await asyncio.sleep(0.05)
        link.close()

    with caplog.at_level(logging.WARNING, logger="gcs.mavlink.serial_link"):
        asyncio.run(main())
    warnings = [r.getMessage() for r in caplog.records if r.name == "gcs.mavlink.serial_link"]
    assert len(warnings) == 1 and "cannot read" in warnings[0]


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("serial:///dev/ttyACM0", "no baud rate"),
        ("serial:///dev/ttyACM0:", "no baud rate"),
        ("serial://:57600", "no device"),
        ("serial:///dev/ttyACM0:fast", "baud rate 'fast' is not a positive number"),
        ("serial:///dev/ttyACM0:0", "baud rate '0' is not a positive number"),
        ("serial:/dev/ttyACM0:57600", "expected serial://DEVICE:BAUD"),
    ],
)
def test_a_malformed_serial_url_says_what_is_wrong(url, problem):
    with pytest.raises(ValueError, match=f"bad serial link URL '{url}': {problem}"):
        SerialUrl.parse(url)


def test_urls_parse_device_and_baud_and_the_last_colon_is_the_baud():
    assert SerialUrl.parse("serial:///dev/ttyACM0:921600") == SerialUrl("/dev/ttyACM0", 921600)
    by_path = "/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0"
    assert SerialUrl.parse(f"serial://{by_path}:57600") == SerialUrl(by_path, 57600)
    check_link_url("serial:///dev/ttyUSB0:57600")
    check_link_url("udpin://0.0.0.0:14540")
    with pytest.raises(ValueError, match="bad link URL 'tcp://h:1'"):
        check_link_url("tcp://h:1")


def test_a_missing_device_is_a_value_error_naming_it(tmp_path: Path):
    missing = tmp_path / "ttyACM9"
    with pytest.raises(ValueError, match=f"serial link 'serial://{missing}:57600': no device {missing}"):
        asyncio.run(SerialLink.open(f"serial://{missing}:57600"))


def test_a_device_in_use_is_refused_naming_it():
    async def main():  # type: ignore[no-untyped-def]
        with pty_pair() as (_, device):
            first = await SerialLink.open(f"serial://{device}:57600")
            try:
                with pytest.raises(OSError, match=f"cannot open {device}: in use"):
                    await SerialLink.open(f"serial://{device}:57600")  # two readers would split the bytes
            finally:
                first.close()

    asyncio.run(main())


def test_open_link_picks_the_link_by_scheme():
    async def main():  # type: ignore[no-untyped-def]
        with pty_pair() as (_, device):
            serial_link = await open_link(f"serial://{device}:57600")
            udp_link = await open_link("udpin://127.0.0.1:0")
            try:
                assert isinstance(serial_link, SerialLink) and serial_link.device == device
                assert isinstance(udp_link, UdpLink)
                MavlinkChannel(serial_link, SimClock())  # a Link as the channel wants one
            finally:
                serial_link.close()
                udp_link.close()

    asyncio.run(main())


def test_fly_accepts_serial_connect_urls(monkeypatch):
    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("the flight started")

    monkeypatch.setattr(gcs.flight.session, "run_fly", refuse)
    result = CliRunner().invoke(app, ["fly", "--connect", "serial:///dev/ttyACM0:921600"])
    assert result.exit_code == 2
    assert "--connect gave 1 URL(s) for 11 aircraft" in result.stderr  # past the URL check
