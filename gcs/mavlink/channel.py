"""A MAVLink channel over one `Link`: decoding, per-link counters and the recorder's tap."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from gcs.clock import Clock
from gcs.mavlink.codec import Decoder, Frame
from gcs.mavlink.transport import Link

log = logging.getLogger(__name__)

# (direction, clock time of the event in s, vehicle sysid, the frame's bytes). It is called
# inline from the receive path, so it must only hand the bytes on (e.g. to a queue).
FrameTap = Callable[[Literal["rx", "tx"], float, int, bytes], None]
FrameHandler = Callable[[Frame], None]

_REORDER_WINDOW = 128  # a "gap" larger than this is a late or repeated frame, not loss


@dataclass(frozen=True)
class LinkCounters:
    frames_sent: int
    frames_received: int
    frames_lost: int
    frames_bad: int
    lost_by_sysid: dict[int, int]


class MavlinkChannel:
    """Decodes what the link receives and hands each frame to `on_frame`, in arrival order.

    `vehicle_sysid` labels transmitted frames for the tap; it is learnt from the first
    autopilot frame if not given.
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
        self._last_seq: dict[tuple[int, int], int] = {}
        self._lost_by_sysid: dict[int, int] = {}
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

    def counters(self) -> LinkCounters:
        return LinkCounters(
            frames_sent=self._sent,
            frames_received=self._received,
            frames_lost=sum(self._lost_by_sysid.values()),
            frames_bad=self._decoder.bad_frames,
            lost_by_sysid=dict(self._lost_by_sysid),
        )

    def close(self) -> None:
        self._link.set_receiver(None)
        self._link.close()

    def _on_datagram(self, data: bytes) -> None:
        for frame in self._decoder.decode(data):
            self._received += 1
            self._count_gap(frame)
            if self.vehicle_sysid == 0 and frame.compid == 1:
                self.vehicle_sysid = frame.sysid
            self._emit_tap("rx", frame.sysid, frame.raw)
            if self.on_frame is not None:
                self.on_frame(frame)

    def _count_gap(self, frame: Frame) -> None:
        # Sequence numbers run per sending component, so gaps are tracked per (sys, comp).
        key = (frame.sysid, frame.compid)
        last = self._last_seq.get(key)
        self._last_seq[key] = frame.seq
        if last is None:
            return
        gap = (frame.seq - last - 1) % 256
        if 0 < gap < _REORDER_WINDOW:
            self._lost_by_sysid[frame.sysid] = self._lost_by_sysid.get(frame.sysid, 0) + gap

    def _emit_tap(self, direction: Literal["rx", "tx"], sysid: int, raw: bytes) -> None:
        if self._tap is None:
            return
        try:
            self._tap(direction, self._clock.now_s(), sysid, raw)
        except Exception:
            # A recorder fault must not take the vehicle link down with it.
            log.exception("frame tap failed; frame not recorded")
