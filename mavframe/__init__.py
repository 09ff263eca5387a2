"""MAVLink 2 framing in one place, shared by the ground station and the mock fleet.

A frame: magic 0xFD, payload length, incompat and compat flags, sequence, system and component
id, a 24-bit message id, the payload (trailing zero bytes trimmed, at least one kept), then
CRC-16/MCRF4XX over everything after the magic plus the message's CRC-extra byte; a signed
frame (incompat flag 0x01) carries 13 more bytes. Layouts and CRC-extras come from pymavlink's
`common` dialect classes, so this cannot disagree with pymavlink on the dialect; both
`gcs.mavlink.fast` and `firmware_sim.mavlink.codec` frame and unframe their hot messages here
with one `struct` call and one CRC call, where pymavlink builds several objects per frame.
"""

from __future__ import annotations

import struct
from collections.abc import Container, Sequence
from typing import Any

from pymavlink.dialects.v20 import common as dialect

MAGIC = 0xFD
HEADER_LEN = 10  # magic included
CHECKSUM_LEN = 2
SIGNED = 0x01  # incompat flag: a signature follows the checksum
SIGNATURE_LEN = 13
_HEADER = struct.Struct("<BBBBBBBHB")
_crc16 = getattr(dialect, "mcrf4xx", None)  # fastcrc's C CRC, pymavlink's own fast path

# A frame taken apart: (message id, payload values in wire order with arrays flat, sysid,
# compid, seq).
Unpacked = tuple[int, tuple[Any, ...], int, int, int]


def crc(data: bytes, crc_extra: int) -> int:
    """CRC-16/MCRF4XX of data followed by the message's CRC-extra byte."""
    if _crc16 is not None:
        return _crc16(bytes((crc_extra,)), _crc16(data, 0xFFFF))
    x25 = dialect.x25crc(data)
    x25.accumulate(bytes((crc_extra,)))
    return x25.crc


def pack(msg_id: int, wire_values: Sequence[Any], sysid: int, compid: int, seq: int) -> bytes:
    """One unsigned frame of message msg_id from its field values in wire order (arrays flat)."""
    cls = dialect.mavlink_map[msg_id]
    payload = cls.unpacker.pack(*wire_values).rstrip(b"\0") or b"\0"
    body = _HEADER.pack(MAGIC, len(payload), 0, 0, seq & 0xFF, sysid, compid, msg_id & 0xFFFF, msg_id >> 16)
    body = body[1:] + payload  # the CRC covers everything after the magic byte
    return b"\xfd" + body + crc(body, cls.crc_extra).to_bytes(2, "little")


def unpack(data: bytes, accept: Container[int]) -> Unpacked | None:
    """`data` taken apart if it is exactly one MAVLink 2 frame of an accepted message id with a
    good CRC and no more payload than the dialect knows; None for anything else. A signed frame's
    signature is not checked here: that is the link's signing gate's (`mavframe.signing`)."""
    n = len(data)
    if n < HEADER_LEN + CHECKSUM_LEN or data[0] != MAGIC or data[2] & ~SIGNED:
        return None
    plen = data[1]
    end = HEADER_LEN + plen + CHECKSUM_LEN  # the CRC's end: the signature follows it
    if n != end + (SIGNATURE_LEN if data[2] else 0):
        return None
    msg_id = data[7] | data[8] << 8 | data[9] << 16
    if msg_id not in accept:
        return None
    cls = dialect.mavlink_map[msg_id]
    if crc(data[1 : end - CHECKSUM_LEN], cls.crc_extra) != data[end - 2] | data[end - 1] << 8:
        return None
    missing = cls.unpacker.size - plen
    if missing < 0:
        return None
    payload = data[HEADER_LEN : end - CHECKSUM_LEN] + bytes(missing)  # trimmed zeros put back
    return msg_id, cls.unpacker.unpack(payload), data[5], data[6], data[4]


def split(data: bytes) -> list[bytes] | None:
    """The frames of a datagram made only of whole MAVLink 2 frames, else None."""
    n = len(data)
    one = n >= HEADER_LEN + CHECKSUM_LEN and n == HEADER_LEN + data[1] + CHECKSUM_LEN
    if one and data[0] == MAGIC and not data[2] & SIGNED:
        return [data]  # the common case: one frame
    frames = []
    i = 0
    while i < n:
        if n - i < HEADER_LEN + CHECKSUM_LEN or data[i] != MAGIC:
            return None
        end = i + HEADER_LEN + data[i + 1] + CHECKSUM_LEN + (SIGNATURE_LEN if data[i + 2] & SIGNED else 0)
        if end > n:
            return None
        frames.append(data[i:end])
        i = end
    return frames
