"""The UDP link on loopback (ephemeral ports only) and the channel's counters and tap."""

import asyncio
import re

import pytest

from gcs.clock import SimClock
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.codec import Encoder
from gcs.mavlink.fake_link import FakeLink
from gcs.mavlink.transport import LinkUrl, UdpLink

pytestmark = pytest.mark.timeout(10)


def test_url_parsing():
    assert LinkUrl.parse("udpin://0.0.0.0:14540") == LinkUrl("in", "0.0.0.0", 14540)
    assert LinkUrl.parse("udpout://127.0.0.1:14580") == LinkUrl("out", "127.0.0.1", 14580)
    assert LinkUrl.parse("udp://10.0.0.2:14541") == LinkUrl("out", "10.0.0.2", 14541)
    for bad in ("tcp://1.2.3.4:5", "udpin://0.0.0.0", "14540"):
        with pytest.raises(ValueError, match="bad link URL"):
            LinkUrl.parse(bad)
    assert LinkUrl.parse("udpin://127.0.0.1:0").port == 0  # bind anywhere (a test's server)


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("udpin://0.0.0.0:65536", "port 65536 out of range"),
        ("udp://h:-1", "port '-1' is not a number"),
        ("udp://h:1:2", "port '1:2' is not a number"),
        ("udpin://[::1]", "no port"),
        ("udpout://10.0.0.2:0", "cannot send to port 0"),
    ],
)
def test_bad_url_errors_name_the_url_and_the_problem(url, problem):
    with pytest.raises(ValueError, match=rf"bad link URL '{re.escape(url)}': {re.escape(problem)}"):
        LinkUrl.parse(url)


async def _wait_for(pred, timeout_s=2.0):
    async with asyncio.timeout(timeout_s):
        while not pred():
            await asyncio.sleep(0.005)


def test_udpin_answers_whoever_sent_last():
    asyncio.run(_udpin_answers_whoever_sent_last())


async def _udpin_answers_whoever_sent_last():
    server = await UdpLink.open("udpin://127.0.0.1:0")
    port = server.local_address[1]
    client = await UdpLink.open(f"udpout://127.0.0.1:{port}")
    try:
        got_server, got_client = [], []
        server.set_receiver(got_server.append)
        client.set_receiver(got_client.append)
        server.send(b"before anyone spoke")  # no peer yet: dropped and counted
        assert server.unsent_no_peer == 1
        client.send(b"ping")
        await _wait_for(lambda: got_server)
        assert server.peer == client.local_address
        server.send(b"pong")
        await _wait_for(lambda: got_client)
        assert (got_server, got_client) == ([b"ping"], [b"pong"])
    finally:
        server.close()
        client.close()


def test_channel_counts_sent_received_lost_and_bad_and_taps_both_ways():
    asyncio.run(_channel_counts_sent_received_lost_and_bad_and_taps_both_ways())


async def _channel_counts_sent_received_lost_and_bad_and_taps_both_ways():
    clock = SimClock(start_s=5.0)
    gcs_end, vehicle_end = FakeLink.pair()
    taps, frames = [], []
    channel = MavlinkChannel(gcs_end, clock, on_frame=frames.append, tap=lambda *a: taps.append(a))
    vehicle = Encoder(sysid=3, compid=1)
    vehicle_end.send(vehicle.heartbeat())  # seq 0
    vehicle.heartbeat()  # seq 1 and 2 never sent: lost
    vehicle.heartbeat()
    vehicle_end.send(vehicle.heartbeat())  # seq 3
    vehicle_end.send(b"\xfd\x01garbage")
    channel.send(Encoder().heartbeat())
    c = channel.counters()
    assert (c.frames_sent, c.frames_received, c.frames_lost, c.frames_bad) == (1, 2, 2, 1)
    assert c.lost_by_sysid == {3: 2}
    assert [f.seq for f in frames] == [0, 3]
    assert [(d, t, s) for d, t, s, _ in taps] == [("rx", 5.0, 3), ("rx", 5.0, 3), ("tx", 5.0, 3)]
    assert taps[0][3] == frames[0].raw


def test_tap_failure_does_not_break_the_link(caplog):
    asyncio.run(_tap_failure_does_not_break_the_link(caplog))


async def _tap_failure_does_not_break_the_link(caplog):
    gcs_end, vehicle_end = FakeLink.pair()
    frames = []

    def broken_tap(*_):
        raise RuntimeError("recorder full")

    MavlinkChannel(gcs_end, SimClock(), on_frame=frames.append, tap=broken_tap)
    vehicle_end.send(Encoder(sysid=1, compid=1).heartbeat())
    assert len(frames) == 1
    assert "frame tap failed" in caplog.text


def test_fake_link_loss_is_seeded_and_latency_delays():
    asyncio.run(_fake_link_loss_is_seeded_and_latency_delays())


async def _fake_link_loss_is_seeded_and_latency_delays():
    def run(seed):
        a, b = FakeLink.pair(loss=0.3, seed=seed)
        got = []
        b.set_receiver(got.append)
        for i in range(200):
            a.send(bytes([i]))
        return got

    assert run(1) == run(1)
    assert 100 < len(run(1)) < 180
    assert run(1) != run(2)

    a, b = FakeLink.pair(latency_s=0.05)
    got = []
    b.set_receiver(got.append)
    a.send(b"x")
    assert got == []
    await _wait_for(lambda: got, timeout_s=1.0)


def test_channel_counts_loss_reordering_and_duplication_per_sender():
    """Frames on the wire, delivered late and twice: every frame is handed on, in arrival
    order, and each sender's numbers are judged on their own (two components of one system
    interleaving their numbers are no loss)."""
    gcs_end, vehicle_end = FakeLink.pair()
    frames = []
    channel = MavlinkChannel(gcs_end, SimClock(), on_frame=frames.append)
    autopilot, camera, other = Encoder(sysid=3, compid=1), Encoder(sysid=3, compid=100), Encoder(sysid=7)
    sent = [autopilot.heartbeat() for _ in range(300)]  # 0..255, 0..43: across the wrap
    camera_frames = [camera.heartbeat() for _ in range(300)]
    order = [1, 0, 2, 3, 3, 5, 4, 8, 7, *range(9, 300)]  # 6 lost, 0/1, 4/5, 7/8 swapped, 3 twice
    for i in order:
        vehicle_end.send(sent[i])
        vehicle_end.send(camera_frames[i])
    vehicle_end.send(other.heartbeat())
    c = channel.counters()
    assert c.frames_received == 2 * len(order) + 1 == len(frames)
    assert [f.seq for f in frames[:6:2]] == [1, 0, 2]
    assert c.of(3).lost == 2 and c.of(3).reordered == 6 and c.of(3).duplicated == 2
    assert c.lost_by_sysid == {3: 2, 7: 0} and c.of(42).lost == 0
    assert (c.frames_lost, c.frames_reordered, c.frames_duplicated) == (2, 6, 2)


def test_a_datagram_the_channel_refuses_does_not_move_the_reply_address():
    asyncio.run(_refused_datagram_keeps_the_peer())


async def _refused_datagram_keeps_the_peer():
    server = await UdpLink.open("udpin://127.0.0.1:0")
    port = server.local_address[1]
    vehicle = await UdpLink.open(f"udpout://127.0.0.1:{port}")
    stranger = await UdpLink.open(f"udpout://127.0.0.1:{port}")
    channel = MavlinkChannel(server, SimClock())
    try:
        vehicle.send(Encoder(1, 1).heartbeat())
        await _wait_for(lambda: server.peer is not None)
        assert server.peer == vehicle.local_address
        stranger.send(b"\xfd\x09 not a frame at all")  # garbage from elsewhere
        await _wait_for(lambda: server.refused == 1)
        assert server.peer == vehicle.local_address  # the setpoints still go to the vehicle
        stranger.send(Encoder(1, 1).heartbeat())  # a frame: PX4's rule, answer who spoke last
        await _wait_for(lambda: server.peer == stranger.local_address)
    finally:
        channel.close()
        for link in (vehicle, stranger):
            link.close()



def test_a_paused_link_reads_nothing_until_resumed_then_all_of_it_in_order():
    asyncio.run(_paused_then_resumed())


async def _paused_then_resumed():
    server = await UdpLink.open("udpin://127.0.0.1:0")
    client = await UdpLink.open(f"udpout://127.0.0.1:{server.local_address[1]}")
    try:
        got: list[bytes] = []
        server.set_receiver(got.append)
        server.pause_reading()
        for i in range(100):
            client.send(b"%d" % i)
        await asyncio.sleep(0.05)
        assert got == []  # paused: the kernel holds them
        server.resume_reading()
        await _wait_for(lambda: len(got) == 100)
        assert got == [b"%d" % i for i in range(100)]
    finally:
        server.close()
        client.close()
