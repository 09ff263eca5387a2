"""Pure MAVLink 2 framing (common dialect): bytes in, messages out, and back.

No sockets, no clocks: the sequence number and every timestamp are arguments. This is the only
module of firmware_sim that touches pymavlink's parser state.

`encode_fields` is the telemetry's fast path: the frame `encode` gives, built from a message's
field values in wire order by `mavframe` (one struct call and one CRC call; the ground station
frames with it too), because pymavlink's packer builds a message object, a header object and
two CRC objects per frame and the fleet sends a few hundred frames per vehicle per simulated
second. Layouts and CRC-extras come from pymavlink's own message classes, so the two paths
cannot disagree on the dialect.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

import mavframe

Message = mavlink.MAVLink_message

_packer = mavlink.MAVLink(None)
_parser = mavlink.MAVLink(None)
_parser.robust_parsing = True


def encode(msg: Message, *, sysid: int, compid: int, seq: int) -> bytes:
    """One MAVLink 2 frame for msg from (sysid, compid) with sequence number seq (0..255)."""
    _packer.srcSystem, _packer.srcComponent, _packer.seq = sysid, compid, seq & 0xFF
    return bytes(msg.pack(_packer))


def encode_fields(msg_id: int, wire_values: Sequence[Any], *, sysid: int, compid: int, seq: int) -> bytes:
    """encode() of the message msg_id whose fields, in wire order with arrays flattened, are
    wire_values; the same bytes (tested), without a pymavlink message."""
    return mavframe.pack(msg_id, wire_values, sysid, compid, seq)


@functools.cache
def _layout(msg_id: int) -> tuple[type[Message], tuple[tuple[str, int, int], ...]]:
    """msg_id's class and its fields in wire order as (name, index of the first value, array
    length or 0 for a scalar)."""
    cls = mavlink.mavlink_map[msg_id]
    fields, at = [], 0
    for name, length in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        fields.append((name, at, length))
        at += max(length, 1)
    return cls, tuple(fields)


def message_of(msg_id: int, wire_values: Sequence[Any]) -> Message:
    """The pymavlink message whose encode() equals encode_fields(msg_id, wire_values)."""
    cls, layout = _layout(msg_id)
    v = wire_values
    return cls(**{name: list(v[at : at + n]) if n else v[at] for name, at, n in layout})


@dataclass(frozen=True)
class Decoded:
    messages: tuple[Message, ...]
    bad_crc: int  # frames whose checksum failed
    malformed: int  # junk bytes, unknown ids, truncated frames

    @property
    def dropped(self) -> int:
        return self.bad_crc + self.malformed


# What clients send every period (setpoints, TIMESYNC answers) and heartbeats: the types worth
# decoding without pymavlink's byte-wise parser. None of them has char fields, which pymavlink
# would turn into str.
HOT_INBOUND = frozenset({
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_TIMESYNC,
    mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, mavlink.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
})  # fmt: skip


def _decode_single(data: bytes) -> Message | None:
    """The message if data is exactly one MAVLink 2 frame of a HOT_INBOUND type with a
    good CRC, as pymavlink would decode it (fields, header); None for anything else."""
    unpacked = mavframe.unpack(data, HOT_INBOUND)
    if unpacked is None:
        return None
    msg_id, values, sysid, compid, seq = unpacked
    msg = message_of(msg_id, values)
    plen = data[1]
    end = mavframe.HEADER_LEN + plen + mavframe.CHECKSUM_LEN  # a signature may follow the CRC
    msg._header = mavlink.MAVLink_header(msg_id, data[2], data[3], plen, seq, sysid, compid)
    msg._msgbuf, msg._crc = bytearray(data), data[end - 2] | data[end - 1] << 8
    return msg


def decode_datagram(data: bytes) -> Decoded:
    """Every frame in one UDP datagram; a datagram never carries state into the next."""
    single = _decode_single(data)
    if single is not None:  # the common case, one setpoint or TIMESYNC per datagram
        return Decoded((single,), 0, 0)
    _parser.buf, _parser.buf_index = bytearray(), 0
    _parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    _parser.have_prefix_error = False
    messages: list[Message] = []
    bad_crc = malformed = 0
    try:
        parsed = _parser.parse_buffer(data) or []
    except Exception:  # pymavlink raises on some corrupt frames even in robust mode
        return Decoded((), 0, 1)
    for item in parsed:
        if isinstance(item, mavlink.MAVLink_bad_data):
            if "CRC" in str(getattr(item, "reason", "")):
                bad_crc += 1
            else:
                malformed += 1
        else:
            messages.append(item)
    if _parser.buf_len() > 0:
        malformed += 1  # a truncated frame at the end of the datagram
    return Decoded(tuple(messages), bad_crc, malformed)


def target_of(msg: Message) -> tuple[int, int] | None:
    """(target_system, target_component) of addressed messages, None for broadcasts."""
    system = getattr(msg, "target_system", None)
    if system is None:
        return None
    return int(system), int(getattr(msg, "target_component", 0))


def is_for(msg: Message, sysid: int, compid: int) -> bool:
    target = target_of(msg)
    return target is None or (target[0] in (0, sysid) and target[1] in (0, compid))


def is_timesync(data: bytes) -> bool:
    """Whether a datagram's first frame is a TIMESYNC, read from its header alone (MAVLink 2 or 1)."""
    if len(data) >= 10 and data[0] == mavlink.PROTOCOL_MARKER_V2:
        return data[7] | data[8] << 8 | data[9] << 16 == mavlink.MAVLINK_MSG_ID_TIMESYNC
    return (
        len(data) >= 6
        and data[0] == mavlink.PROTOCOL_MARKER_V1
        and data[5] == mavlink.MAVLINK_MSG_ID_TIMESYNC
    )
