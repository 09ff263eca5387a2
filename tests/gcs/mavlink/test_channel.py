"""Frames sent together share datagrams; every frame is still counted and tapped on its own."""

from gcs.clock import SimClock
from gcs.mavlink.channel import MAX_DATAGRAM_BYTES, MavlinkChannel
from gcs.mavlink.codec import Decoder, Encoder


class _Wire:
    def __init__(self) -> None:
        self.datagrams: list[bytes] = []

    def send(self, data: bytes) -> None:
        self.datagrams.append(data)

    def set_receiver(self, receiver) -> None:  # type: ignore[no-untyped-def]
        pass

    def close(self) -> None:
        pass


def test_send_all_packs_frames_into_datagrams_below_the_cap():
    enc = Encoder()
    frames = [enc.set_attitude_target(i, 1, (1.0, 0.0, 0.0, 0.0), 0.5) for i in range(60)]
    frames.append(enc.timesync(1, 20_000_000))
    wire, tapped = _Wire(), []
    channel = MavlinkChannel(wire, SimClock(), tap=lambda d, t, s, raw: tapped.append(raw), vehicle_sysid=1)
    channel.send_all(frames)
    assert tapped == frames and channel.counters().frames_sent == len(frames)
    assert len(wire.datagrams) == -(-sum(map(len, frames)) // MAX_DATAGRAM_BYTES)
    assert all(len(d) <= MAX_DATAGRAM_BYTES for d in wire.datagrams)
    assert b"".join(wire.datagrams) == b"".join(frames)
    decoded = [f.raw for d in wire.datagrams for f in Decoder().decode(d)]
    assert decoded == frames  # no frame is cut at a datagram boundary
    channel.send_all(frames[:2])
    assert wire.datagrams[-1] == frames[0] + frames[1]
