"""The loop's hot MAVLink 2 messages packed and unpacked with one precompiled struct each.

pymavlink's parser feeds a frame through several Python calls per byte range and builds a full
message object; its packer builds a header object and two CRC objects per frame. For the few
types that go every period (telemetry in, setpoints and TIMESYNC out) this module does the
same work with one `struct` call and one CRC call, from pymavlink's own message metadata, so
the bytes are pymavlink's exactly (tested at byte level against it). Decoded messages are
light named tuples with pymavlink's field names, which is all their readers use.

A datagram may carry several frames (MAVLink allows it, older PX4 releases packed one loop
iteration's messages, and a bridge may batch); `split_frames` cuts a datagram of whole
MAVLink 2 frames at their boundaries so each can take this path. Anything else (other types,
MAVLink 1, signed frames, a bad CRC, a datagram that is not a clean run of MAVLink 2 frames)
is not handled here and goes through pymavlink as before.
"""

from __future__ import annotations

import struct
from collections import namedtuple
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gcs.mavlink._dialect import mav

_V2_MAGIC = 0xFD
_HEADER = struct.Struct("<BBBBBBBHB")
_HEADER_LEN = 10
_crc16 = mav.mcrf4xx  # fastcrc's CRC-16/MCRF4XX (pymavlink's own fast path)


def _x25(data: bytes, crc_extra: int) -> int:
    if _crc16 is not None:
        return _crc16(bytes((crc_extra,)), _crc16(data, 0xFFFF))
    crc = mav.x25crc(data)
    crc.accumulate(bytes((crc_extra,)))
    return crc.crc


@dataclass(frozen=True)
class _Spec:
    msg_id: int
    name: str
    crc_extra: int
    unpacker: struct.Struct  # the payload in wire order, arrays flat
    make: Callable[[tuple[Any, ...]], Any]  # wire values -> message


def _light_type(cls: Any) -> Any:
    """A named tuple with the message's fields (arrays as lists) and pymavlink's get_type()."""
    base = namedtuple(cls.msgname.title().replace("_", "") + "Msg", cls.ordered_fieldnames)  # type: ignore[misc]
    name = cls.msgname
    return type(base.__name__, (base,), {
        "__slots__": (),
        "get_type": lambda self: name,
        "to_dict": lambda self: {"mavpackettype": name, **self._asdict()},
    })  # fmt: skip


def _spec(cls: Any) -> _Spec:
    lengths = tuple(cls.array_lengths)
    light = _light_type(cls)
    if any(lengths):
        slices = []
        start = 0
        for n in lengths:
            slices.append((start, n))
            start += max(n, 1)

        def make(values: tuple[Any, ...]) -> Any:
            return light(*(values[s] if n == 0 else list(values[s : s + n]) for s, n in slices))

    else:
        make = light._make
    return _Spec(cls.id, cls.msgname, cls.crc_extra, cls.unpacker, make)


HOT_TYPES = (
    mav.MAVLink_heartbeat_message,
    mav.MAVLink_local_position_ned_message,
    mav.MAVLink_attitude_quaternion_message,
    mav.MAVLink_timesync_message,
    mav.MAVLink_extended_sys_state_message,
    mav.MAVLink_set_attitude_target_message,
    # Streamed by PX4 at 0.5-5 Hz per vehicle and read rarely, but at a hundred vehicles their
    # pymavlink parses were a few percent of the ground station's time.
    mav.MAVLink_sys_status_message,
    mav.MAVLink_system_time_message,
    mav.MAVLink_home_position_message,
    mav.MAVLink_battery_status_message,
    mav.MAVLink_command_ack_message,
)
_SPECS: dict[int, _Spec] = {cls.id: _spec(cls) for cls in HOT_TYPES}


_SIGNED = 0x01  # incompat flag: a 13-byte signature follows the checksum
_SIGNATURE_LEN = 13


def split_frames(data: bytes) -> list[bytes] | None:
    """The MAVLink 2 frames of a datagram made only of whole MAVLink 2 frames, else None."""
    n = len(data)
    if n >= 12 and data[0] == _V2_MAGIC and n == _HEADER_LEN + data[1] + 2 and not data[2] & _SIGNED:
        return [data]  # the common case: one frame
    frames = []
    i = 0
    while i < n:
        if n - i < 12 or data[i] != _V2_MAGIC:
            return None
        end = i + _HEADER_LEN + data[i + 1] + 2 + (_SIGNATURE_LEN if data[i + 2] & _SIGNED else 0)
        if end > n:
            return None
        frames.append(data[i:end])
        i = end
    return frames


def decode_one(data: bytes) -> tuple[Any, str, int, int, int] | None:
    """(message, type name, sysid, compid, seq) if `data` is exactly one unsigned MAVLink 2
    frame of a hot type with a good CRC; None for anything else (the caller falls back)."""
    n = len(data)
    if n < 12 or data[0] != _V2_MAGIC or data[2] != 0:
        return None
    plen = data[1]
    if n != _HEADER_LEN + plen + 2:
        return None
    spec = _SPECS.get(data[7] | data[8] << 8 | data[9] << 16)
    if spec is None:
        return None
    if _x25(data[1 : _HEADER_LEN + plen], spec.crc_extra) != data[n - 2] | data[n - 1] << 8:
        return None
    payload = data[_HEADER_LEN : _HEADER_LEN + plen]
    size = spec.unpacker.size
    if plen < size:
        payload = payload + bytes(size - plen)  # MAVLink 2 trims trailing zero bytes
    elif plen > size:
        return None
    return spec.make(spec.unpacker.unpack(payload)), spec.name, data[5], data[6], data[4]


def encode(msg_id: int, values: Sequence[Any], sysid: int, compid: int, seq: int) -> bytes:
    """One MAVLink 2 frame of a hot type from its field values in wire order (arrays flat)."""
    spec = _SPECS[msg_id]
    payload = spec.unpacker.pack(*values)
    plen = len(payload)
    while plen > 1 and payload[plen - 1] == 0:
        plen -= 1
    header = _HEADER.pack(_V2_MAGIC, plen, 0, 0, seq, sysid, compid, msg_id & 0xFFFF, msg_id >> 16)
    body = header[1:] + payload[:plen]
    crc = _x25(body, spec.crc_extra)
    return b"\xfd" + body + bytes((crc & 0xFF, crc >> 8))
