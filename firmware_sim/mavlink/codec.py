"""Pure MAVLink 2 framing (common dialect): bytes in, messages out, and back.

No sockets, no clocks: the sequence number and every timestamp are arguments. This is the only
module of firmware_sim that touches pymavlink's parser state.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

Message = mavlink.MAVLink_message

_packer = mavlink.MAVLink(None)
_parser = mavlink.MAVLink(None)
_parser.robust_parsing = True


def encode(msg: Message, *, sysid: int, compid: int, seq: int) -> bytes:
    """One MAVLink 2 frame for msg from (sysid, compid) with sequence number seq (0..255)."""
    _packer.srcSystem, _packer.srcComponent, _packer.seq = sysid, compid, seq & 0xFF
    return bytes(msg.pack(_packer))


@dataclass(frozen=True)
class Decoded:
    messages: tuple[Message, ...]
    bad_crc: int  # frames whose checksum failed
    malformed: int  # junk bytes, unknown ids, truncated frames

    @property
    def dropped(self) -> int:
        return self.bad_crc + self.malformed


def decode_datagram(data: bytes) -> Decoded:
    """Every frame in one UDP datagram; a datagram never carries state into the next."""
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
