"""Byte-level tests of the ground station's codec."""

import math
import struct

from hypothesis import given
from hypothesis import strategies as st

from gcs.mavlink import ids
from gcs.mavlink.codec import (
    Decoder,
    Encoder,
    arm_params,
    land_params,
    message_interval_params,
    px4_set_mode_params,
    takeoff_params,
)

finite = st.floats(-1e4, 1e4, allow_nan=False, width=32)


def header(raw: bytes) -> tuple:
    """(magic, len, incompat, compat, seq, sysid, compid, msgid) of a MAVLink 2 frame."""
    magic, length, inc, comp, seq, sysid, compid, lo, hi = struct.unpack_from("<BBBBBBBHB", raw)
    return magic, length, inc, comp, seq, sysid, compid, lo | hi << 16


def payload(raw: bytes) -> bytes:
    return raw[10:-2]


def test_heartbeat_bytes_are_a_gcs_heartbeat_from_our_ids():
    raw = Encoder(sysid=250, compid=191).heartbeat()
    assert header(raw) == (0xFD, len(payload(raw)), 0, 0, 0, 250, 191, 0)
    # custom_mode u32, type, autopilot, base_mode, system_status, version (MAVLink 2
    # truncates trailing zeros, so pad back before unpacking).
    body = payload(raw).ljust(9, b"\0")
    assert struct.unpack("<IBBBBB", body) == (0, 6, 8, 0, 4, 3)  # GCS, INVALID, ACTIVE


def test_default_ids_are_255_190_and_sequence_counts_per_encoder():
    enc = Encoder()
    first, second = enc.heartbeat(), enc.timesync(1, 2)
    assert header(first)[4:7] == (0, 255, 190)
    assert header(second)[4:7] == (1, 255, 190)
    assert header(Encoder().heartbeat())[4] == 0  # another link has its own sequence


def test_command_long_payload_layout():
    cmd, params = arm_params(True, force=True)
    raw = Encoder().command_long(3, cmd, params, confirmation=2)
    assert header(raw)[7] == 76
    body = payload(raw).ljust(33, b"\0")
    *p, command, tsys, tcomp, conf = struct.unpack("<7fHBBB", body)
    assert (command, tsys, tcomp, conf) == (400, 3, 1, 2)
    assert p == [1.0, 21196.0, 0, 0, 0, 0, 0]


def test_command_param_builders():
    assert px4_set_mode_params(6) == (176, (1.0, 6.0, 0.0))
    assert px4_set_mode_params(4, 6) == (176, (1.0, 4.0, 6.0))
    cmd, p = takeoff_params(12.5)
    assert cmd == 22 and p[6] == 12.5 and math.isnan(p[4]) and math.isnan(p[5])
    assert land_params()[0] == 21
    assert message_interval_params(32, 50.0) == (511, (32.0, 20000.0))
    assert message_interval_params(32, 0.0) == (511, (32.0, -1.0))


def test_set_attitude_target_bytes():
    raw = Encoder().set_attitude_target(1234, 2, (1.0, 0.0, 0.0, 0.0), 0.5)
    assert header(raw)[7] == 82
    body = payload(raw).ljust(39, b"\0")
    t_ms, qw, qx, qy, qz, *rates, thrust, tsys, tcomp, mask = struct.unpack("<I4f3ffBBB", body)
    assert rates == [0.0, 0.0, 0.0]
    assert (t_ms, tsys, tcomp, mask) == (1234, 2, 1, 7)
    assert (qw, qx, qy, qz, thrust) == (1.0, 0.0, 0.0, 0.0, 0.5)


def test_position_target_masks_what_is_not_given():
    dec = Decoder()
    full = dec.decode(Encoder().set_position_target_local_ned(0, 1, (1, 2, -3), (0, 0, 0), 0.5))
    pos_only = dec.decode(Encoder().set_position_target_local_ned(0, 1, (1, 2, -3)))
    assert full[0].msg.type_mask == 64 | 128 | 256 | 2048
    assert pos_only[0].msg.type_mask == 8 | 16 | 32 | 64 | 128 | 256 | 1024 | 2048
    assert full[0].msg.coordinate_frame == 1 and (full[0].msg.x, full[0].msg.z) == (1.0, -3.0)


@given(
    t_ms=st.integers(0, 2**32 - 1),
    sysid=st.integers(1, 254),
    q=st.tuples(finite, finite, finite, finite),
    thrust=st.floats(0, 1, width=32),
)
def test_attitude_target_round_trip(t_ms, sysid, q, thrust):
    frames = Decoder().decode(Encoder().set_attitude_target(t_ms, sysid, q, thrust))
    (f,) = frames
    assert f.msg_type == "SET_ATTITUDE_TARGET"
    assert (f.msg.time_boot_ms, f.msg.target_system, f.msg.thrust) == (t_ms, sysid, thrust)
    assert tuple(f.msg.q) == q


@given(tc1=st.integers(0, 2**63 - 1), ts1=st.integers(0, 2**63 - 1))
def test_timesync_round_trip(tc1, ts1):
    (f,) = Decoder().decode(Encoder().timesync(tc1, ts1))
    assert (f.msg.tc1, f.msg.ts1) == (tc1, ts1)


def test_decoder_returns_raw_frames_and_header_fields():
    enc = Encoder(sysid=7, compid=1)
    blob = enc.heartbeat() + enc.timesync(0, 20_000_000)
    frames = Decoder().decode(blob)
    assert [f.msg_type for f in frames] == ["HEARTBEAT", "TIMESYNC"]
    assert [(f.sysid, f.compid, f.seq) for f in frames] == [(7, 1, 0), (7, 1, 1)]
    assert b"".join(f.raw for f in frames) == blob


def test_bad_crc_and_garbage_are_counted_not_raised():
    enc, dec = Encoder(), Decoder()
    corrupt = bytearray(enc.heartbeat())
    corrupt[-1] ^= 0xFF
    assert dec.decode(bytes(corrupt)) == []
    assert dec.decode(b"not mavlink at all") == []
    assert dec.bad_frames == 2
    # garbage before a good frame in one datagram: the good frame survives
    assert [f.msg_type for f in dec.decode(b"xx" + enc.heartbeat())] == ["HEARTBEAT"]


def test_truncated_frame_does_not_swallow_the_next_datagram():
    enc, dec = Encoder(), Decoder()
    hb = enc.heartbeat()
    assert dec.decode(hb[:7]) == []
    assert [f.msg_type for f in dec.decode(enc.heartbeat())] == ["HEARTBEAT"]
    assert dec.bad_frames == 1


def test_unknown_message_ids_decode_as_unknown_frames():
    # an id no dialect defines: counted as received, not interpreted, not CRC-checked
    raw = bytearray(Encoder().heartbeat())
    raw[7:10] = (60000).to_bytes(3, "little")
    (f,) = Decoder().decode(bytes(raw))
    assert f.msg_type == "UNKNOWN_60000" and f.sysid == 255


def test_px4_modes_from_custom_mode():
    assert ids.px4_modes(6 << 16) == (6, 0)
    assert ids.px4_modes(4 << 16 | 6 << 24) == (4, 6)


@given(st.binary(max_size=300))
def test_decoder_never_raises(data):
    Decoder().decode(data)
