"""Hostile input for the ground station's decoders: garbage, valid frames bit-flipped, cut or
glued, and well-formed frames it must refuse (unsigned, or signed with another key)."""

from __future__ import annotations

import random

from pymavlink.dialects.v20 import common as mav

from mavframe.signing import sign


def valid_frames(sysid: int) -> list[bytes]:
    """What a vehicle sends: telemetry, acknowledgements, a status text."""
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    msgs = [
        mav.MAVLink_heartbeat_message(2, 12, 157, 6 << 16, 4, 3),
        mav.MAVLink_local_position_ned_message(1000, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3),
        mav.MAVLink_attitude_quaternion_message(1000, 1.0, 0.0, 0.0, 0.0, 0, 0, 0, [0, 0, 0, 0]),
        mav.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190),
        mav.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0),
        mav.MAVLink_statustext_message(6, b"Armed by external command"),
        mav.MAVLink_timesync_message(0, 123456789),
    ]
    return [bytes(msg.pack(m)) for msg in msgs]


def forged_telemetry(rng: random.Random, sysid: int) -> bytes:
    """A position the vehicle never reported, stamped newer than anything it sent: a ground
    station that took it would fly the formation from it."""
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    pos = [rng.uniform(-50, 50) for _ in range(3)]
    stamp_ms = rng.randrange(10**7, 2**32 - 1)
    return bytes(mav.MAVLink_local_position_ned_message(stamp_ms, *pos, 0.0, 0.0, 0.0).pack(m))


def hostile_datagram(rng: random.Random, sysid: int, wrong_key: bytes) -> bytes:
    """One datagram of one of six kinds, none of which a signed link may act on."""
    frames = [*valid_frames(sysid), forged_telemetry(rng, sysid)]
    frame = rng.choice(frames)
    kind = rng.randrange(6)
    if kind == 0:  # bytes
        return rng.randbytes(rng.randrange(1, 300))
    if kind == 1:  # a frame with bits flipped
        raw = bytearray(frame)
        for _ in range(rng.randrange(1, 4)):
            raw[rng.randrange(len(raw))] ^= 1 << rng.randrange(8)
        return bytes(raw)
    if kind == 2:  # cut short, or glued to junk
        return frame[: rng.randrange(1, len(frame))] if rng.random() < 0.5 else frame + rng.randbytes(7)
    if kind == 3:  # several frames in one datagram, one corrupted
        glued = bytearray(b"".join(rng.sample(frames, 3)))
        glued[rng.randrange(len(glued))] ^= 0xFF
        return bytes(glued)
    if kind == 4:  # well-formed, unsigned
        return frame
    return sign(frame, wrong_key, 0, rng.randrange(2**47))  # well-formed, the wrong key
