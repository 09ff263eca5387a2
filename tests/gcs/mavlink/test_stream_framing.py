"""The serial link's frame splitter, byte by byte: frames cut anywhere, noise between them."""

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v10 import common as mav1
from pymavlink.dialects.v20 import common as mav2

from gcs.mavlink.codec import Decoder
from gcs.mavlink.stream_framing import MAX_FRAME_LEN, MavlinkFrameSplitter

pytestmark = pytest.mark.timeout(120)

SECRET_KEY = bytes(range(32))
# What keeps the line busy after the bytes under test: no start byte in it, so a false start
# near the end is settled (its CRC fails) instead of waiting for bytes that never come.
LINE_GOES_ON = bytes(MAX_FRAME_LEN)


def encoder(version: str, sysid: int, compid: int, seq: int):  # type: ignore[no-untyped-def]
    mav = (mav1 if version == "v1" else mav2).MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    if version == "v2-signed":
        mav.signing.secret_key = SECRET_KEY
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 1
        mav.signing.timestamp = 1_000_000
    return mav


def heartbeat(version: str = "v2", sysid: int = 1, seq: int = 0) -> bytes:
    mav = encoder(version, sysid, 1, seq)
    return bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))


@st.composite
def frames(draw: st.DrawFn) -> bytes:
    """A valid MAVLink 1, 2 or signed 2 frame; payloads of random bytes hold start bytes too."""
    version = draw(st.sampled_from(["v1", "v2", "v2-signed"]))
    mav = encoder(version, draw(st.integers(1, 255)), draw(st.integers(0, 255)), draw(st.integers(0, 255)))
    kind = draw(st.sampled_from(["ftp", "heartbeat", "statustext"]))
    if kind == "ftp":  # 251 payload bytes, trailing zeros trimmed in MAVLink 2: any length
        data = draw(st.binary(max_size=251))
        msg = mav.file_transfer_protocol_encode(0, 1, 1, list(data + bytes(251 - len(data))))
    elif kind == "heartbeat":
        msg = mav.heartbeat_encode(draw(st.integers(0, 20)), 12, 0, draw(st.integers(0, 255)), 4)
    else:
        msg = mav.statustext_encode(6, draw(st.binary(max_size=50)))
    return bytes(msg.pack(mav))


def chunked(stream: bytes, cuts: list[int]) -> list[bytes]:
    bounds = [0, *sorted(c % (len(stream) + 1) for c in cuts), len(stream)]
    return [stream[a:b] for a, b in itertools.pairwise(bounds)]


def feed_all(splitter: MavlinkFrameSplitter, chunks: list[bytes]) -> list[bytes]:
    out: list[bytes] = []
    for chunk in chunks:
        out += splitter.feed(chunk)
    return out


@settings(max_examples=200, deadline=None)
@given(st.lists(frames(), min_size=1, max_size=12), st.lists(st.integers(0, 10_000), max_size=30))
def test_any_chunking_of_valid_frames_gives_back_exactly_the_frames(sent, cuts):
    splitter = MavlinkFrameSplitter()
    got = feed_all(splitter, chunked(b"".join(sent), cuts))
    assert got == sent
    assert splitter.skipped_bytes == 0 and splitter.pending_bytes == 0 and splitter.frames == len(sent)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.binary(max_size=40), frames()), min_size=1, max_size=10),
    st.lists(st.integers(0, 10_000), max_size=30),
)
def test_noise_between_frames_is_skipped_and_every_frame_comes_out(noisy, cuts):
    sent = [frame for _, frame in noisy]
    stream = b"".join(noise + frame for noise, frame in noisy) + LINE_GOES_ON
    splitter = MavlinkFrameSplitter()
    assert feed_all(splitter, chunked(stream, cuts)) == sent
    assert splitter.skipped_bytes == len(stream) - sum(map(len, sent))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=600), max_size=8))
def test_noise_alone_never_raises_and_holds_back_less_than_a_frame(chunks):
    splitter = MavlinkFrameSplitter()
    for chunk in chunks:
        for frame in splitter.feed(chunk):  # a frame out of noise needs a CRC to match by chance
            assert len(Decoder().decode(frame)) == 1
        assert splitter.pending_bytes < MAX_FRAME_LEN


def test_a_signed_frame_keeps_its_13_signature_bytes():
    signed = heartbeat("v2-signed")
    assert signed[2] & 0x01 and len(signed) == 10 + signed[1] + 2 + 13
    got = MavlinkFrameSplitter().feed(b"\x00" + signed + signed)
    assert got == [signed, signed]
    reader = mav2.MAVLink(None)
    reader.signing.secret_key = SECRET_KEY
    assert reader.parse_buffer(got[0])[0].get_signed()  # the signature checks out: all of it kept


def test_one_byte_at_a_time():
    frame = heartbeat("v1")
    splitter = MavlinkFrameSplitter()
    got = [splitter.feed(frame[i : i + 1]) for i in range(len(frame))]
    assert got == [[]] * (len(frame) - 1) + [[frame]]


def test_a_false_start_holds_frames_back_until_the_line_goes_on():
    frame = heartbeat()
    splitter = MavlinkFrameSplitter()
    assert splitter.feed(b"\xfd\xff\x00" + frame) == []  # claims 255 payload bytes: wait for them
    assert splitter.feed(LINE_GOES_ON) == [frame]  # its CRC fails: the real frame behind it is found


def test_frames_no_frame_can_be_are_skipped():
    frame = heartbeat()
    unknown_flag = frame[:2] + b"\x02" + frame[3:]  # an incompat flag nobody knows
    bad_crc = frame[:-1] + bytes([frame[-1] ^ 0xFF])
    unknown_id = frame[:7] + b"\xff\xff\xff" + frame[10:]  # CRC-extra unknown
    splitter = MavlinkFrameSplitter()
    assert splitter.feed(unknown_flag + bad_crc + unknown_id + frame + LINE_GOES_ON) == [frame]


def test_split_frames_decode_as_the_channel_reads_them():
    stream = b"".join(heartbeat(sysid=7, seq=seq) for seq in range(3))
    decoder = Decoder()
    decoded = [f for raw in MavlinkFrameSplitter().feed(stream) for f in decoder.decode(raw)]
    assert [(f.msg_type, f.sysid, f.seq) for f in decoded] == [("HEARTBEAT", 7, 0), ("HEARTBEAT", 7, 1),
                                                                ("HEARTBEAT", 7, 2)]  # fmt: skip
    assert decoder.bad_frames == 0
