"""The hot-message fast path gives pymavlink's bytes and fields exactly, and declines the rest."""

import struct

from hypothesis import given
from hypothesis import strategies as st

from gcs.mavlink import fast
from gcs.mavlink._dialect import mav
from gcs.mavlink.codec import Decoder, Encoder

f32 = st.floats(-1e4, 1e4, allow_nan=False, width=32)
u8 = st.integers(0, 255)
u32 = st.integers(0, 2**32 - 1)
i64 = st.integers(-(2**63), 2**63 - 1)


def _packer(sysid: int = 1, compid: int = 1, seq: int = 0):  # type: ignore[no-untyped-def]
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    m.seq = seq
    return m


def _pymavlink_fields(raw: bytes) -> tuple[str, dict]:  # type: ignore[type-arg]
    parser = mav.MAVLink(None)
    (msg,) = parser.parse_buffer(raw)
    return msg.get_type(), {f: getattr(msg, f) for f in msg.get_fieldnames()}


def _assert_same(raw: bytes) -> None:
    got = fast.decode_one(raw)
    assert got is not None
    msg, name, sysid, compid, seq = got
    ref_name, ref = _pymavlink_fields(raw)
    assert name == ref_name == msg.get_type()
    assert repr({f: getattr(msg, f) for f in ref}) == repr(ref)  # repr: exact, and NaN equals NaN
    assert (sysid, compid, seq) == (raw[5], raw[6], raw[4])


@given(u32, f32, f32, f32, f32, f32, f32, u8, u8)
def test_telemetry_decodes_as_pymavlink_does(t, x, y, z, vx, vy, vz, sysid, seq):
    lpn = mav.MAVLink_local_position_ned_message(t, x, y, z, vx, vy, vz)
    _assert_same(bytes(lpn.pack(_packer(sysid, 1, seq))))
    q = mav.MAVLink_attitude_quaternion_message(t, x, y, z, vx, vy, vz, 0.0, [0.0, 0.0, 0.0, 0.0])
    _assert_same(bytes(q.pack(_packer(sysid, 1, seq))))


@given(i64, i64, u32, u8, u8, u8)
def test_timesync_heartbeat_and_ext_state_decode_as_pymavlink_does(tc1, ts1, custom, a, b, c):
    _assert_same(bytes(mav.MAVLink_timesync_message(tc1, ts1).pack(_packer())))
    _assert_same(bytes(mav.MAVLink_heartbeat_message(a, b, c, custom, a, 3).pack(_packer())))
    _assert_same(bytes(mav.MAVLink_extended_sys_state_message(a, b).pack(_packer())))


i32 = st.integers(-(2**31), 2**31 - 1)
u16 = st.integers(0, 2**16 - 1)


@given(u32, i32, u16, u8, f32)
def test_the_slower_streams_decode_as_pymavlink_does(a32, s32, a16, a8, f):
    m = mav
    messages = [
        m.MAVLink_sys_status_message(
            a32, a32, a32, a16, a16, -1, a8 % 101 - 1, a16, a16, a16, a16, a16, a16, a32, a32, a32
        ),
        m.MAVLink_system_time_message(a32 * 1000, a32),
        m.MAVLink_home_position_message(s32, s32, s32, f, f, f, [1.0, f, 0.0, 0.0], f, f, f, a32),
        m.MAVLink_battery_status_message(
            0, 1, 1, a8 % 100, [a16] * 10, -1, s32, s32, a8 % 101, 0, 0, [a16] * 4, 0, a32
        ),
    ]
    for msg in messages:
        _assert_same(bytes(msg.pack(_packer())))
    _assert_same(bytes(m.MAVLink_command_ack_message(a16, a8, a8, s32, a8, a8).pack(_packer())))


@given(u32, u8, st.lists(f32, min_size=4, max_size=4), f32, f32, f32, st.floats(0, 1, width=32), u8)
def test_the_encoder_gives_pymavlink_bytes(t, target, q, roll, pitch, yaw, thrust, seq):
    enc = Encoder()
    enc._mav.seq = seq
    ours = enc.set_attitude_target(t, target, q, thrust, body_rates_frd_rad_s=(roll, pitch, yaw))
    ref = mav.MAVLink_set_attitude_target_message(t, target, 1, 7, q, roll, pitch, yaw, thrust)
    assert ours == bytes(ref.pack(_packer(255, 190, seq)))
    _assert_same(ours)


@given(i64, i64)
def test_timesync_and_heartbeat_bytes_are_pymavlink_bytes(tc1, ts1):
    enc = Encoder()
    assert enc.timesync(tc1, ts1) == bytes(mav.MAVLink_timesync_message(tc1, ts1).pack(_packer(255, 190, 0)))
    hb = mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
    )
    assert enc.heartbeat() == bytes(hb.pack(_packer(255, 190, 1)))


i16 = st.integers(-(2**15) + 1, 2**15 - 1)


@given(st.integers(0, 2**64 - 1), st.lists(f32, min_size=4, max_size=4), i32, i32, i32, i16)
def test_the_motion_capture_relays_messages_are_pymavlinks(t, q, lat, lon, alt, v):
    rates = (0.1, 0.2, 0.3)
    hil = mav.MAVLink_hil_state_quaternion_message(t, q, *rates, lat, lon, alt, v, -v, 0, 7, 9, v, 0, 1)
    _assert_same(bytes(hil.pack(_packer(4, 1, 9))))
    enc = Encoder(200, 197)
    ours = enc.vision_odometry(t, q[:3], q, q[1:])
    nan, unknown = float("nan"), [float("nan")] * 21
    ref = mav.MAVLink_odometry_message(
        t, mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_NED, *q[:3], q, *q[1:], nan, nan, nan,
        unknown, unknown, 0, mav.MAV_ESTIMATOR_TYPE_VISION, 100,
    )  # fmt: skip
    assert ours == bytes(ref.pack(_packer(200, 197, 0)))
    _assert_same(ours)
    origin = mav.MAVLink_set_gps_global_origin_message(4, lat, lon, alt, 0)
    assert enc.set_gps_global_origin(4, lat, lon, alt) == bytes(origin.pack(_packer(200, 197, 1)))


def test_anything_unusual_is_left_to_pymavlink():
    raw = bytes(mav.MAVLink_local_position_ned_message(1, 1.0, 2.0, 3.0, 0, 0, 0).pack(_packer()))
    bad_crc = raw[:-1] + bytes([raw[-1] ^ 0xFF])
    two = raw + raw
    signed = raw[:2] + b"\x01" + raw[3:]
    other = bytes(mav.MAVLink_statustext_message(6, b"hello").pack(_packer()))
    for data in (bad_crc, two, signed, raw[:-3], other, b"", b"\xfe" + raw[1:]):
        assert fast.decode_one(data) is None


def test_the_decoder_still_counts_a_bad_crc_and_splits_two_frames():
    raw = bytes(mav.MAVLink_local_position_ned_message(1, 1.0, 2.0, 3.0, 0, 0, 0).pack(_packer()))
    decoder = Decoder()
    assert decoder.decode(raw[:-1] + bytes([raw[-1] ^ 0xFF])) == []
    assert decoder.bad_frames == 1
    assert [f.msg_type for f in decoder.decode(raw + raw)] == ["LOCAL_POSITION_NED"] * 2
    (frame,) = decoder.decode(raw)
    assert frame.raw == raw and frame.msg.x == 1.0 and struct.unpack_from("<I", raw, 10)[0] == 1


def _mixed_frames(kinds: list[int], seq0: int) -> list[bytes]:
    m = _packer(sysid=3, compid=1, seq=seq0)
    makers = [
        lambda: mav.MAVLink_local_position_ned_message(20, 1.0, -2.0, -3.5, 0.25, 0, -1.0),
        lambda: mav.MAVLink_attitude_quaternion_message(20, 1.0, 0, 0, 0, 0.1, 0.2, 0.3),
        lambda: mav.MAVLink_timesync_message(0, 20_000_000),
        lambda: mav.MAVLink_statustext_message(6, b"not a hot type"),
        lambda: mav.MAVLink_sys_status_message(1, 1, 1, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0),
    ]
    return [bytes(makers[k]().pack(m)) for k in kinds]


@given(st.lists(st.integers(0, 4), min_size=1, max_size=8), u8)
def test_a_datagram_of_several_frames_decodes_as_pymavlink_does(kinds, seq0):
    frames = _mixed_frames(kinds, seq0)
    got = Decoder().decode(b"".join(frames))
    ref = mav.MAVLink(None).parse_buffer(b"".join(frames))
    assert [f.raw for f in got] == frames
    assert [f.msg_type for f in got] == [m.get_type() for m in ref]
    for frame, msg in zip(got, ref, strict=True):
        assert {k: getattr(frame.msg, k) for k in msg.get_fieldnames()} == {
            k: getattr(msg, k) for k in msg.get_fieldnames()
        }
        assert frame.seq == msg.get_seq() and frame.sysid == 3


def test_split_frames_declines_what_is_not_a_clean_run_of_frames():
    a, b = _mixed_frames([0, 2], 0)
    assert fast.split_frames(a + b) == [a, b]
    assert fast.split_frames(b"") == []
    for data in (a + b[:-1], a + b"\x00", b"\xfe" + a[1:], a[:5]):
        assert fast.split_frames(data) is None
    decoder = Decoder()
    assert [f.msg_type for f in decoder.decode(a + b[:-1])] == ["LOCAL_POSITION_NED"]
    assert decoder.bad_frames == 1  # the cut frame, counted; the whole one still arrives
