"""Byte-level tests of the pure codec and telemetry builders (no sockets, no clocks)."""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from firmware_sim.autopilot.commander import LandedState
from firmware_sim.autopilot.modes import FlightMode
from firmware_sim.mavlink import codec, telemetry
from firmware_sim.mavlink.snapshot import VehicleSnapshot
from flightmath.geodesy import GeoPoint

M = mavlink


def x25_crc(data: bytes) -> int:
    """MAVLink's CRC-16/MCRF4XX, written out independently of pymavlink."""
    crc = 0xFFFF
    for byte in data:
        tmp = byte ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def frame(seq: int, sysid: int, compid: int, msg_id: int, payload: bytes, crc_extra: int) -> bytes:
    payload = payload.rstrip(b"\0") or b"\0"  # MAVLink 2 trims trailing zeros (keeps one)
    header = struct.pack("<BBBBBBB", len(payload), 0, 0, seq, sysid, compid, msg_id & 0xFF)
    header += struct.pack("<BB", (msg_id >> 8) & 0xFF, msg_id >> 16)
    crc = x25_crc(header + payload + bytes([crc_extra]))
    return b"\xfd" + header + payload + struct.pack("<H", crc)


def test_heartbeat_bytes_match_a_hand_built_frame() -> None:
    msg = M.MAVLink_heartbeat_message(2, 12, 0x81, 4 << 16 | 3 << 24, 4, 3)
    payload = struct.pack("<IBBBBB", 4 << 16 | 3 << 24, 2, 12, 0x81, 4, 3)
    assert codec.encode(msg, sysid=3, compid=1, seq=200) == frame(200, 3, 1, 0, payload, 50)


def test_trailing_zeros_are_trimmed_as_mavlink2_requires() -> None:
    msg = M.MAVLink_attitude_message(1234, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    payload = struct.pack("<Iffffff", 1234, 0.5, 0, 0, 0, 0, 0)
    encoded = codec.encode(msg, sysid=1, compid=1, seq=0)
    assert encoded == frame(0, 1, 1, 30, payload, 39)
    assert encoded[1] == 8  # time_boot_ms + roll only


def test_seq_wraps_at_256() -> None:
    msg = M.MAVLink_system_time_message(1, 2)
    assert codec.encode(msg, sysid=1, compid=1, seq=256 + 7)[4] == 7


def test_decode_counts_bad_crc_truncation_and_junk() -> None:
    good = codec.encode(M.MAVLink_system_time_message(5, 6), sysid=1, compid=1, seq=1)
    assert len(codec.decode_datagram(good + good).messages) == 2
    flipped = bytearray(good)
    flipped[12] ^= 0x10
    assert codec.decode_datagram(bytes(flipped)).bad_crc == 1
    truncated = codec.decode_datagram(good[:-3])
    assert truncated.messages == () and truncated.malformed == 1
    junk_then_good = codec.decode_datagram(b"\x00\x01junk" + good)
    assert len(junk_then_good.messages) == 1 and junk_then_good.malformed >= 1


@given(
    st.floats(width=32, allow_nan=False),
    st.floats(width=32, allow_nan=False),
    st.integers(0, 2**32 - 1),
    st.integers(0, 255),
)
def test_attitude_round_trip_is_exact_in_float32(roll: float, yaw: float, t_ms: int, seq: int) -> None:
    msg = M.MAVLink_attitude_message(t_ms, roll, 0.25, yaw, 0.0, -1.5, 3.0)
    (decoded,) = codec.decode_datagram(codec.encode(msg, sysid=9, compid=1, seq=seq)).messages
    assert (decoded.time_boot_ms, decoded.roll, decoded.yaw) == (t_ms, roll, yaw)
    assert decoded.get_seq() == seq and decoded.get_srcSystem() == 9


def test_addressing_rules() -> None:
    arm = M.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    assert codec.is_for(arm, 2, 1) and not codec.is_for(arm, 3, 1)
    assert codec.is_for(M.MAVLink_command_long_message(0, 0, 400, 0, 1, 0, 0, 0, 0, 0, 0), 3, 1)
    assert not codec.is_for(M.MAVLink_command_long_message(2, 5, 400, 0, 1, 0, 0, 0, 0, 0, 0), 2, 1)
    assert codec.is_for(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), 2, 1)  # broadcast


def _snapshot(**kw: object) -> VehicleSnapshot:
    base = dict(
        sysid=1,
        time_us=12_345_678,
        pos_ned_m=(111.195, 0.0, -10.0),
        vel_ned_m_s=(1.0, -2.0, 0.5),
        q_body_to_ned=(1.0, 0.0, 0.0, 0.0),
        rate_body_rad_s=(0.0, 0.0, 0.0),
        euler_rad=(0.0, 0.0, np.pi / 2),
        armed=True,
        mode=FlightMode.OFFBOARD,
        landed_state=LandedState.IN_AIR,
        prearm_ok=True,
        origin=GeoPoint(47.0, 8.0, 500.0),
        origin_set_us=768_000,
        home_ned_m=(0.0, 0.0, 0.0),
    )
    base.update(kw)
    return VehicleSnapshot(**base)  # type: ignore[arg-type]


def test_telemetry_builders_encode_px4_conventions() -> None:
    s = _snapshot()
    hb = telemetry.BUILDERS[M.MAVLINK_MSG_ID_HEARTBEAT](s)
    assert hb.custom_mode == 6 << 16 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    gpi = telemetry.BUILDERS[M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT](s)
    assert gpi.time_boot_ms == 12_345
    assert gpi.lat == 470_010_000 and gpi.lon == 80_000_000  # 111.195 m north = 0.001 deg
    assert (gpi.alt, gpi.relative_alt) == (510_000, 10_000)
    assert (gpi.vx, gpi.vy, gpi.vz, gpi.hdg) == (100, -200, 50, 9000)
    assert telemetry.extended_sys_state(s).landed_state == M.MAV_LANDED_STATE_IN_AIR
    status = telemetry.sys_status(_snapshot(prearm_ok=False))
    # as PX4 SIH: the pre-arm bit in health once the checks pass, never in present
    assert not status.onboard_control_sensors_present & M.MAV_SYS_STATUS_PREARM_CHECK
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    passed = telemetry.sys_status(_snapshot(prearm_ok=True))
    assert passed.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert telemetry.BUILDERS[M.MAVLINK_MSG_ID_TIMESYNC](s).ts1 == 12_345_678_000
    assert telemetry.system_time(s).time_unix_usec == telemetry.SIM_EPOCH_UNIX_US + 12_345_678
    origin = telemetry.BUILDERS[M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN](s)
    assert (origin.latitude, origin.longitude, origin.altitude, origin.time_usec) == (
        470_000_000,
        80_000_000,
        500_000,
        768_000,
    )
    home = telemetry.home_position(_snapshot(home_ned_m=(-111.195, 0.0, 0.25)))
    assert (home.latitude, home.longitude, home.altitude) == (469_990_000, 80_000_000, 499_750)
    assert (home.x, home.y, home.z) == pytest.approx((-111.195, 0.0, 0.25))


_F32 = st.floats(-1e6, 1e6, width=32) | st.just(0.0)


def _int(fmt: str) -> st.SearchStrategy[int]:
    bits = struct.calcsize(fmt) * 8
    if fmt.isupper():
        return st.integers(0, 2**bits - 1)
    return st.integers(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)


def _wire_values(msg_id: int) -> st.SearchStrategy[tuple[object, ...]]:
    """Values in wire order for msg_id's fields, zeros likely (trailing ones get trimmed)."""
    fmt = M.mavlink_map[msg_id].unpacker.format.lstrip("<")
    codes = "".join(c * int(n or 1) for n, c in re.findall(r"(\d*)([a-zA-Z])", fmt))
    parts = [(_F32 if c in "fd" else _int(c)) | st.just(0) for c in codes]
    return st.tuples(*parts)


@pytest.mark.parametrize("msg_id", sorted(telemetry.WIRE_FIELDS))
@given(data=st.data(), seq=st.integers(0, 255), sysid=st.integers(1, 255))
def test_fast_frames_are_pymavlinks_bytes(msg_id: int, data: st.DataObject, seq: int, sysid: int) -> None:
    values = data.draw(_wire_values(msg_id))
    cls = M.mavlink_map[msg_id]
    # The pymavlink message built by keyword, independently of codec.message_of.
    by_name, at = {}, 0
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        by_name[name] = list(values[at : at + n]) if n else values[at]
        at += max(n, 1)
    expected = codec.encode(cls(**by_name), sysid=sysid, compid=1, seq=seq)
    assert codec.encode_fields(msg_id, values, sysid=sysid, compid=1, seq=seq) == expected
    assert codec.encode(codec.message_of(msg_id, values), sysid=sysid, compid=1, seq=seq) == expected


def test_fast_frames_match_a_hand_built_frame() -> None:
    payload = struct.pack("<Iffffff", 1234, 0.5, 0, 0, 0, 0, 0)
    fields = (1234, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert codec.encode_fields(30, fields, sysid=1, compid=1, seq=300) == frame(44, 1, 1, 30, payload, 39)
    assert codec.encode_fields(0, (0,) * 6, sysid=1, compid=1, seq=0)[1] == 1  # all zero: one byte


def test_every_hot_stream_has_a_builder_with_its_values() -> None:
    s = _snapshot(q_body_to_ned=(0.9, 0.1, -0.3, 0.2), rate_body_rad_s=(0.1, 0.2, 0.3))
    for msg_id, fields in telemetry.WIRE_FIELDS.items():
        msg = telemetry.BUILDERS[msg_id](s)
        assert msg.id == msg_id
        assert codec.encode(msg, sysid=1, compid=1, seq=0) == codec.encode_fields(
            msg_id, fields(s), sysid=1, compid=1, seq=0
        )


def _pymavlink_decode(data: bytes) -> list[object]:
    parser = M.MAVLink(None)
    parser.robust_parsing = True
    return parser.parse_buffer(data) or []


@pytest.mark.parametrize("msg_id", sorted(codec.HOT_INBOUND))
@given(data=st.data(), seq=st.integers(0, 255), sysid=st.integers(1, 255))
def test_fast_decoding_is_pymavlinks(msg_id: int, data: st.DataObject, seq: int, sysid: int) -> None:
    raw = codec.encode_fields(msg_id, data.draw(_wire_values(msg_id)), sysid=sysid, compid=190, seq=seq)
    assert codec._decode_single(raw) is not None  # the fast path took it
    (got,) = codec.decode_datagram(raw).messages
    (want,) = _pymavlink_decode(raw)
    assert got.to_dict() == want.to_dict() and got.get_type() == want.get_type()
    assert vars(got.get_header()) == vars(want.get_header())
    assert got.get_msgbuf() == want.get_msgbuf()


def test_what_the_fast_decoder_declines_still_decodes() -> None:
    timesync = codec.encode_fields(M.MAVLINK_MSG_ID_TIMESYNC, (5, 6), sysid=9, compid=1, seq=1)
    command = codec.encode(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), sysid=9,
                           compid=1, seq=2)  # fmt: skip
    bad_crc = timesync[:-1] + bytes([timesync[-1] ^ 1])
    for raw in (timesync + timesync, command, bad_crc, timesync[:-1]):
        assert codec._decode_single(raw) is None
    assert len(codec.decode_datagram(timesync + command).messages) == 2
    assert codec.decode_datagram(command).messages[0].command == 400
    assert codec.decode_datagram(bad_crc).bad_crc == 1


@given(st.lists(st.floats(-1, 1), min_size=8, max_size=8))
def test_scalar_quaternion_product_matches_flightmath(values: list[float]) -> None:
    from firmware_sim.vehicle import quaternion_product
    from flightmath import quaternion

    a, b = values[:4], values[4:]
    assert quaternion_product(a, b) == pytest.approx(
        tuple(quaternion.multiply(np.array(a), np.array(b))), abs=1e-12
    )
