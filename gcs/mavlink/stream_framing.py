"""Whole MAVLink frames out of a byte stream, where nothing marks where a frame ends.

A UDP datagram holds whole frames, which is what `gcs.mavlink.codec.Decoder` expects: it drops
the bytes left over at a datagram's end as a truncated frame. A serial port hands over whatever
bytes have arrived, a frame cut anywhere and line noise in between, so a serial link cuts its
stream at frame boundaries with `MavlinkFrameSplitter` first and hands on one frame at a time.

A frame is a start byte (0xFE: MAVLink 1, 0xFD: MAVLink 2), its payload length, the rest of the
header, the payload and a CRC-16 over all but the start byte plus the message's CRC-extra; a
MAVLink 2 frame with the signed incompat flag carries a 13-byte signature after the CRC. The
CRC is what tells a frame from noise that happens to hold a start byte: a candidate whose CRC
fails, whose message id the dialect does not know (its CRC-extra is unknown, so it cannot be
checked), or whose incompat flags are not understood (the MAVLink 2 rule: drop such a frame) is
no frame, and the search resumes one byte after its start byte, so a real frame hidden behind a
false start is still found.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import mavframe
from gcs.mavlink._dialect import mav

V1_MAGIC = 0xFE
V2_MAGIC = 0xFD
V1_HEADER_LEN = 6  # magic, length, seq, sysid, compid, msgid
V2_HEADER_LEN = mavframe.HEADER_LEN  # adds incompat and compat flags and a 24-bit msgid
CHECKSUM_LEN = mavframe.CHECKSUM_LEN
SIGNATURE_LEN = mavframe.SIGNATURE_LEN
MAX_FRAME_LEN = V2_HEADER_LEN + 255 + CHECKSUM_LEN + SIGNATURE_LEN  # 280
_UNDERSTOOD_INCOMPAT_FLAGS = mavframe.SIGNED
_START = re.compile(rb"[\xfd\xfe]")

CrcExtraLookup = Callable[[int], int | None]  # message id -> its CRC-extra byte, None if unknown


def dialect_crc_extra(msg_id: int) -> int | None:
    """The CRC-extra of a message of the ground station's dialect (`gcs.mavlink._dialect`)."""
    cls = mav.mavlink_map.get(msg_id)
    return None if cls is None else cls.crc_extra


class MavlinkFrameSplitter:
    """Feed it the stream's bytes as they come; it returns the whole frames completed so far.

    Never raises on any input. It holds back at most one unfinished candidate frame (under
    `MAX_FRAME_LEN` bytes): a false start whose claimed length runs past the bytes received so
    far is resolved when more bytes arrive. `skipped_bytes` counts what was dropped as noise.
    """

    def __init__(self, crc_extra: CrcExtraLookup = dialect_crc_extra) -> None:
        self._crc_extra = crc_extra
        self._buffer = bytearray()
        self.frames = 0
        self.skipped_bytes = 0

    @property
    def pending_bytes(self) -> int:
        """Bytes held back: the start of a frame not complete yet."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[bytes]:
        buffer = self._buffer
        buffer += data
        frames: list[bytes] = []
        pos = 0
        while True:
            found = _START.search(buffer, pos)
            if found is None:
                self.skipped_bytes += len(buffer) - pos
                pos = len(buffer)
                break
            start = found.start()
            self.skipped_bytes += start - pos
            length = self._candidate_length(buffer, start)
            if length is None:  # not all of it here yet
                pos = start
                break
            if length == 0 or not self._crc_matches(buffer, start):
                self.skipped_bytes += 1
                pos = start + 1
                continue
            frames.append(bytes(buffer[start : start + length]))
            pos = start + length
        del buffer[:pos]
        self.frames += len(frames)
        return frames

    @staticmethod
    def _candidate_length(buffer: bytearray, start: int) -> int | None:
        """The whole frame's length if one starts at `start`, 0 if none can, None if the bytes
        that tell (or the rest of the frame) have not arrived."""
        available = len(buffer) - start
        if buffer[start] == V1_MAGIC:
            if available < 2:
                return None
            length = V1_HEADER_LEN + buffer[start + 1] + CHECKSUM_LEN
        else:
            if available < 3:
                return None
            flags = buffer[start + 2]
            if flags & ~_UNDERSTOOD_INCOMPAT_FLAGS:
                return 0
            length = V2_HEADER_LEN + buffer[start + 1] + CHECKSUM_LEN
            if flags & mavframe.SIGNED:
                length += SIGNATURE_LEN
        return length if available >= length else None

    def _crc_matches(self, buffer: bytearray, start: int) -> bool:
        """Whether the candidate's CRC is right for its message id."""
        payload_len = buffer[start + 1]
        if buffer[start] == V1_MAGIC:
            msg_id = buffer[start + 5]
            crc_end = start + V1_HEADER_LEN + payload_len
        else:
            msg_id = buffer[start + 7] | buffer[start + 8] << 8 | buffer[start + 9] << 16
            crc_end = start + V2_HEADER_LEN + payload_len
        crc_extra = self._crc_extra(msg_id)
        if crc_extra is None:
            return False
        expected = buffer[crc_end] | buffer[crc_end + 1] << 8
        return mavframe.crc(bytes(buffer[start + 1 : crc_end]), crc_extra) == expected
