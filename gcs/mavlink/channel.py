"""A MAVLink channel over one `Link`: decoding, per-link counters and the recorder's tap."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from gcs.clock import Clock
from gcs.mavlink.codec import Decoder, Frame
from gcs.mavlink.sequence import SequenceCounter
from gcs.mavlink.transport import Link

log = logging.getLogger(__name__)

# (direction, clock time of the event in s, vehicle sysid, the frame's bytes). It is called
# inline from the receive path, so it must only hand the bytes on (e.g. to a queue).
FrameTap = Callable[[Literal["rx", "tx"], float, int, bytes], None]
FrameHandler = Callable[[Frame], None]


@dataclass(frozen=True)
class SequenceCounts:
    """Frames of one system (all its components) by sequence number (`gcs.mavlink.sequence`)."""

    lost: int = 0
    reordered: int = 0
    duplicated: int = 0


@dataclass(frozen=True)
class LinkCounters:
    frames_sent: int
    frames_received: int
    frames_bad: int
    by_sysid: dict[int, SequenceCounts] = field(default_factory=dict)

    @property
    def frames_lost(self) -> int:
        return sum(c.lost for c in self.by_sysid.values())

    @property
    def frames_reordered(self) -> int:
        return sum(c.reordered for c in self.by_sysid.values())

    @property
    def frames_duplicated(self) -> int:
        return sum(c.duplicated for c in self.by_sysid.values())

    @property
    def lost_by_sysid(self) -> dict[int, int]:
        return {sysid: c.lost for sysid, c in self.by_sysid.items()}

    def of(self, sysid: int) -> SequenceCounts:
        """One system's counts (all zero if it sent nothing)."""
        return self.by_sysid.get(sysid, SequenceCounts())


class MavlinkChannel:
    """Decodes what the link receives and hands each frame to `on_frame`, in arrival order.

    Late and repeated frames are handed on too, and counted per sender by sequence number
    (`gcs.mavlink.sequence`); whether a sample is news is for the vehicle layer to judge, by
    the sample's own stamp. `vehicle_sysid` labels transmitted frames for the tap; it is
    learnt from the first autopilot frame if not given.
    """

    def __init__(
        self,
        link: Link,
        clock: Clock,
        on_frame: FrameHandler | None = None,
        tap: FrameTap | None = None,
        vehicle_sysid: int = 0,
    ) -> None:
        self._link = link
        self._clock = clock
        self._decoder = Decoder()
        self.on_frame = on_frame
        self._tap = tap
        self.vehicle_sysid = vehicle_sysid
        self._sequences: dict[tuple[int, int], SequenceCounter] = {}
        self._sent = 0
        self._received = 0
        link.set_receiver(self._on_datagram)

    def send(self, raw: bytes) -> None:
        """Send one encoded frame."""
        self._sent += 1
        self._emit_tap("tx", self.vehicle_sysid, raw)
        self._link.send(raw)

    def send_all(self, frames: list[bytes]) -> None:
        # One datagram per frame, as PX4 and QGroundControl send (and as the mock fleet's
        # one-frame fast path expects); packing a period's two frames measured no faster.
        for raw in frames:
            self.send(raw)

    @property
    def frames_received(self) -> int:
        return self._received

    def counters(self) -> LinkCounters:
        by_sysid: dict[int, SequenceCounts] = {}
        for (sysid, _compid), seq in self._sequences.items():
            c = by_sysid.get(sysid, SequenceCounts())
            by_sysid[sysid] = SequenceCounts(
                c.lost + seq.lost, c.reordered + seq.reordered, c.duplicated + seq.duplicated
            )
        return LinkCounters(self._sent, self._received, self._decoder.bad_frames, by_sysid)

    def close(self) -> None:
        self._link.set_receiver(None)
        self._link.close()

    def _on_datagram(self, data: bytes) -> bool:
        """False when the datagram held no frame (garbage): the link must not answer its sender."""
        frames = self._decoder.decode(data)
        for frame in frames:
            self._received += 1
            self._count_sequence(frame)
            if self.vehicle_sysid == 0 and frame.compid == 1:
                self.vehicle_sysid = frame.sysid
            self._emit_tap("rx", frame.sysid, frame.raw)
            if self.on_frame is not None:
                self.on_frame(frame)
        return bool(frames)

    def _count_sequence(self, frame: Frame) -> None:
        # Sequence numbers run per sending component, so each (sys, comp) has its own counter.
        key = (frame.sysid, frame.compid)
        counter = self._sequences.get(key)
        if counter is None:
            self._sequences[key] = SequenceCounter(frame.seq)
        else:
            counter.add(frame.seq)

    def _emit_tap(self, direction: Literal["rx", "tx"], sysid: int, raw: bytes) -> None:
        if self._tap is None:
            return
        try:
            self._tap(direction, self._clock.now_s(), sysid, raw)
        except Exception:
            # A recorder fault must not take the vehicle link down with it.
            log.exception("frame tap failed; frame not recorded")
