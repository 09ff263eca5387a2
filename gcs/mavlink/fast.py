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

from collections import namedtuple
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import mavframe
from gcs.mavlink._dialect import mav


@dataclass(frozen=True)
class _Spec:
    name: str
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
    return _Spec(cls.msgname, make)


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
    # The motion-capture relay on PX4 SIH (gcs.autopilot.sih_truth): a truth sample in and a
    # vision sample out, 50 Hz per vehicle; through pymavlink the relay was 24.5 % of the
    # ground station's main-thread samples in the 11-aircraft mocap triangle (py-spy, 2026-12-18).
    mav.MAVLink_hil_state_quaternion_message,
    mav.MAVLink_odometry_message,
)
_SPECS: dict[int, _Spec] = {cls.id: _spec(cls) for cls in HOT_TYPES}


def split_frames(data: bytes) -> list[bytes] | None:
    """The MAVLink 2 frames of a datagram made only of whole MAVLink 2 frames, else None."""
    return mavframe.split(data)


def decode_one(data: bytes) -> tuple[Any, str, int, int, int] | None:
    """(message, type name, sysid, compid, seq) if `data` is exactly one MAVLink 2 (signed or not)
    frame of a hot type with a good CRC; None for anything else (the caller falls back)."""
    unpacked = mavframe.unpack(data, _SPECS)
    if unpacked is None:
        return None
    msg_id, values, sysid, compid, seq = unpacked
    spec = _SPECS[msg_id]
    return spec.make(values), spec.name, sysid, compid, seq


def encode(msg_id: int, values: Sequence[Any], sysid: int, compid: int, seq: int) -> bytes:
    """One MAVLink 2 frame of a hot type from its field values in wire order (arrays flat)."""
    if msg_id not in _SPECS:
        raise KeyError(f"message {msg_id} is not one of the hot types")
    return mavframe.pack(msg_id, values, sysid, compid, seq)
