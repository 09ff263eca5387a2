"""The ground station's signing stage: what it sends is signed, and a vehicle's telemetry reaches
the channel only if it is signed with the key and fresh."""

from __future__ import annotations

import asyncio
import time

from pymavlink.dialects.v20 import common as mav

from gcs.mavlink.codec import Encoder
from gcs.mavlink.fake_link import FakeLink
from gcs.mavlink.signed_link import GCS_LINK_ID, SignedLink
from gcs.mavlink.transport import UdpLink
from mavframe.signing import Signing, Verdict

KEY = bytes(range(32))
NOW = 1_797_000_000.0


def _vehicle_heartbeat() -> bytes:
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    return bytes(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(m))


def test_telemetry_passes_only_signed_with_the_key_and_fresh():
    ours, theirs = FakeLink.pair()
    link = SignedLink(ours, KEY, "l1", now_unix_s=lambda: NOW)
    got: list[bytes] = []
    link.set_receiver(got.append)
    vehicle = Signing(KEY, 0, lambda: NOW)
    signed = vehicle.sign(_vehicle_heartbeat())
    theirs.send(_vehicle_heartbeat())  # unsigned
    theirs.send(Signing(bytes(32), 0, lambda: NOW).sign(_vehicle_heartbeat()))  # another key
    theirs.send(signed)
    theirs.send(signed)  # replayed
    assert got == [signed]
    counts = link.gate.counts
    for verdict in (Verdict.UNSIGNED, Verdict.BAD_SIGNATURE, Verdict.ACCEPTED, Verdict.REPLAYED):
        assert counts[verdict] == 1


def test_what_the_ground_station_sends_is_signed_as_its_link():
    ours, _theirs = FakeLink.pair()
    link = SignedLink(ours, KEY, "l1", now_unix_s=lambda: NOW)
    link.send(Encoder().heartbeat())
    (frame,) = ours.sent
    assert frame[-13] == GCS_LINK_ID
    assert Signing(KEY, 0, lambda: NOW).judge(frame) is Verdict.ACCEPTED


def test_an_unsigned_frame_from_a_stranger_does_not_take_the_link():
    asyncio.run(_unsigned_stranger())


async def _unsigned_stranger():
    server = await UdpLink.open("udpin://127.0.0.1:0")
    port = server.local_address[1]
    vehicle = await UdpLink.open(f"udpout://127.0.0.1:{port}")
    stranger = await UdpLink.open(f"udpout://127.0.0.1:{port}")
    link = SignedLink(server, KEY, "l1")
    got: list[bytes] = []
    link.set_receiver(got.append)
    try:
        vehicle.send(Signing(KEY, 0, time.time).sign(_vehicle_heartbeat()))
        async with asyncio.timeout(2):
            while server.peer is None:
                await asyncio.sleep(0.005)
        stranger.send(_vehicle_heartbeat())  # a well-formed frame, unsigned
        async with asyncio.timeout(2):
            while server.refused == 0:
                await asyncio.sleep(0.005)
        assert server.peer == vehicle.local_address and len(got) == 1
    finally:
        link.close()
        vehicle.close()
        stranger.close()
