"""MAVLink 2 signing, byte for byte against pymavlink, and the spec's acceptance rules."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

import mavframe
from mavframe.signing import (
    EPOCH_2015_UNIX_S,
    Signing,
    SigningGate,
    SigningKeyError,
    Verdict,
    load_key,
    sign,
    timestamp_of,
    write_new_key,
)

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
NOW_UNIX_S = 1_797_000_000.0


def _pymavlink(sysid: int = 255, compid: int = 190, key: bytes | None = None, link_id: int = 0,
               timestamp: int = 0) -> mav.MAVLink:  # fmt: skip
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        m.signing.secret_key, m.signing.link_id, m.signing.timestamp = key, link_id, timestamp
        m.signing.sign_outgoing = True
    return m


def _arm(m: mav.MAVLink) -> bytes:
    return bytes(mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m))


@settings(max_examples=200, deadline=None)
@given(
    seq=st.integers(0, 255), sysid=st.integers(1, 255), link_id=st.integers(0, 255),
    timestamp=st.integers(0, 2**48 - 1), x=st.floats(-1e6, 1e6), thrust=st.floats(0, 1),
)  # fmt: skip
def test_our_signature_is_pymavlinks_byte_for_byte(seq, sysid, link_id, timestamp, x, thrust):
    unsigned, signer = _pymavlink(sysid), _pymavlink(sysid, key=KEY, link_id=link_id, timestamp=timestamp)
    unsigned.seq = signer.seq = seq
    msg = mav.MAVLink_set_attitude_target_message(7, 1, 1, 7, [1.0, x, 0.0, 0.0], 0, 0, 0, thrust)
    theirs = bytes(msg.pack(signer))
    ours = sign(bytes(msg.pack(unsigned)), KEY, link_id, timestamp)
    assert ours == theirs
    receiver = _pymavlink(key=KEY)
    receiver.signing.timestamp = timestamp
    assert receiver.check_signature(bytearray(ours), sysid, 190)


def test_a_signed_frame_still_unpacks_and_its_signature_is_extra():
    frame = sign(_arm(_pymavlink()), KEY, 3, 42)
    assert frame[2] == mavframe.SIGNED and len(frame) == len(_arm(_pymavlink())) + mavframe.SIGNATURE_LEN
    got = mavframe.unpack(frame, {mav.MAVLINK_MSG_ID_COMMAND_LONG})
    assert got is not None and got[0] == mav.MAVLINK_MSG_ID_COMMAND_LONG and got[2:4] == (255, 190)
    assert mavframe.unpack(frame[:-1], {mav.MAVLINK_MSG_ID_COMMAND_LONG}) is None
    with pytest.raises(ValueError):
        sign(frame, KEY, 3, 43)  # already signed


def _signing(key: bytes = KEY, now: list[float] | None = None) -> Signing:
    clock = now if now is not None else [NOW_UNIX_S]
    return Signing(key, 0, lambda: clock[0])


def test_accepted_then_replayed_then_a_newer_one_accepted():
    sender, receiver = _signing(), _signing()
    first = sender.sign(_arm(_pymavlink()))
    assert receiver.judge(first) is Verdict.ACCEPTED
    assert receiver.judge(first) is Verdict.REPLAYED  # the same captured frame again
    assert receiver.judge(sender.sign(_arm(_pymavlink()))) is Verdict.ACCEPTED


def test_unsigned_wrong_key_and_allowed_unsigned():
    receiver = _signing()
    assert receiver.judge(_arm(_pymavlink())) is Verdict.UNSIGNED
    assert receiver.judge(_signing(OTHER_KEY).sign(_arm(_pymavlink()))) is Verdict.BAD_SIGNATURE
    radio = bytes(mav.MAVLink_radio_status_message(200, 190, 10, 90, 80, 0, 0).pack(_pymavlink(3, 68)))
    assert receiver.judge(radio) is Verdict.UNSIGNED_ALLOWED
    broken = radio[:-1] + bytes((radio[-1] ^ 1,))  # found by the fuzz test: a bad CRC is no pass
    assert receiver.judge(broken) is Verdict.UNSIGNED
    v1 = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    heartbeat_v1 = bytes(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(v1, force_mavlink1=True))
    assert heartbeat_v1[0] == 0xFE and receiver.judge(heartbeat_v1) is Verdict.UNSIGNED


def test_a_new_stream_a_minute_behind_is_too_old_and_just_under_a_minute_is_not():
    now = [NOW_UNIX_S]
    receiver = _signing(now=now)
    stamp = timestamp_of(NOW_UNIX_S)
    old = sign(_arm(_pymavlink(sysid=10)), KEY, 0, stamp - 60 * 100_000 - 1)
    assert receiver.judge(old) is Verdict.TOO_OLD
    recent = sign(_arm(_pymavlink(sysid=11)), KEY, 0, stamp - 59 * 100_000)
    assert receiver.judge(recent) is Verdict.ACCEPTED


def test_a_forged_far_future_frame_does_not_lock_the_real_sender_out():
    sender, receiver = _signing(), _signing()
    forged = sign(_arm(_pymavlink()), OTHER_KEY, 0, timestamp_of(NOW_UNIX_S) + 10**9)
    assert receiver.judge(forged) is Verdict.BAD_SIGNATURE
    assert receiver.judge(sender.sign(_arm(_pymavlink()))) is Verdict.ACCEPTED


def test_our_timestamp_is_the_clock_and_never_runs_back():
    now = [NOW_UNIX_S]
    s = _signing(now=now)
    a = int.from_bytes(s.sign(_arm(_pymavlink()))[-12:-6], "little")
    assert a == timestamp_of(NOW_UNIX_S) == int((NOW_UNIX_S - EPOCH_2015_UNIX_S) * 100_000)
    now[0] -= 3600.0  # the clock stepped back an hour
    b = int.from_bytes(s.sign(_arm(_pymavlink()))[-12:-6], "little")
    assert b == a + 1


def test_the_gate_keeps_only_accepted_frames_and_logs_each_kind_once(caplog):
    sender = _signing()
    gate = SigningGate(_signing(), "vehicle 1", logging.getLogger("test"))
    good = sender.sign(_arm(_pymavlink()))
    unsigned = _arm(_pymavlink())
    with caplog.at_level(logging.WARNING):
        assert gate.inbound(good) == good
        assert gate.inbound(unsigned) is None
        assert gate.inbound(unsigned) is None
        assert gate.inbound(good + unsigned) is None  # the good one again: replayed
        newer = sender.sign(_arm(_pymavlink()))
        assert gate.inbound(unsigned + newer) == newer
        assert gate.inbound(b"\x00junk") is None
    assert gate.counts[Verdict.ACCEPTED] == 2
    assert gate.counts[Verdict.UNSIGNED] == 5 and gate.counts[Verdict.REPLAYED] == 1
    assert gate.rejected == 6
    assert len([r for r in caplog.records if "unsigned" in r.getMessage()]) == 1


def test_key_files(tmp_path: Path):
    good = tmp_path / "good.key"
    good.write_text(KEY.hex() + "\n")
    os.chmod(good, 0o600)
    assert load_key(good) == KEY
    readable = tmp_path / "readable.key"
    readable.write_text(KEY.hex() + "\n")
    os.chmod(readable, 0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        load_key(readable)
    for name, text in (("short", "abcd\n"), ("two-lines", KEY.hex() + "\n" + KEY.hex() + "\n"),
                       ("not-hex", "z" * 64 + "\n"), ("empty", "")):  # fmt: skip
        bad = tmp_path / name
        bad.write_text(text)
        os.chmod(bad, 0o600)
        with pytest.raises(SigningKeyError, match="64 hex characters"):
            load_key(bad)
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key(tmp_path / "missing.key")


def test_a_new_key_file_reads_back_is_private_and_never_overwritten(tmp_path: Path):
    path = tmp_path / "fleet.key"
    key = write_new_key(path)
    assert load_key(path) == key and len(key) == 32
    assert path.stat().st_mode & 0o777 == 0o600
    with pytest.raises(FileExistsError):
        write_new_key(path)
    assert load_key(path) == key
