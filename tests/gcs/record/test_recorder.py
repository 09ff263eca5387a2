import json
import os
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common

from gcs.agents.kinematics import NeighbourState
from gcs.record.channels import neighbour_json
from gcs.record.reader import RecordingTruncated, read_messages, read_metadata
from gcs.record.recorder import FlightRecorder


def frames(n):
    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    return [mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav) for _ in range(n)]


def test_round_trip_raw_frames_decode_and_counts_match(tmp_path):
    path = tmp_path / "f.mcap"
    rec = FlightRecorder(path, {"mission": "triangle"}, {"mission.toml": "x = 1"})
    sent = frames(500)
    for i, raw in enumerate(sent):
        rec.raw("l0", "rx", i * 0.02, raw)
    rec.json("/events", "gcs.Event", {"type": "object"}, 1.0, {"event": "armed"})
    rec.close()
    msgs = list(read_messages(path, strict=True))
    raw = [m for m in msgs if m.topic == "/mavlink/l0/rx"]
    assert [m.data for m in raw] == sent
    assert rec.counts["/mavlink/l0/rx"] == 500
    mav = common.MAVLink(None)
    assert all(mav.parse_char(m.data).get_type() == "HEARTBEAT" for m in raw)
    assert read_metadata(path)["flight"] == {"mission": "triangle"}


def test_cut_file_reads_up_to_the_cut_with_a_clear_message(tmp_path):
    path = tmp_path / "f.mcap"
    rec = FlightRecorder(path, {}, {})
    for i, raw in enumerate(frames(20000)):
        rec.raw("l1", "tx", i * 0.001, raw)
    rec.close()
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    readable = list(read_messages(cut))
    assert 0 < len(readable) < 20000
    with pytest.raises(RecordingTruncated, match=r"truncated or corrupt after \d+ messages"):
        list(read_messages(cut, strict=True))


def test_a_slow_writer_never_holds_up_the_caller(tmp_path):
    """The loop only queues: builds that take 50 ms each on the writer thread cost it nothing."""

    def slow(i):
        time.sleep(0.05)
        return [("/slow", "gcs.Slow", {"type": "object"}, i * 0.02, {"i": i})]

    rec = FlightRecorder(tmp_path / "f.mcap", {}, {})
    started = time.perf_counter()
    for i in range(20):
        rec.submit(slow, i)
        rec.raw("l0", "tx", i * 0.02, b"\xfd")
    assert time.perf_counter() - started < 0.2  # 20 × 50 ms = 1 s of work queued, none waited for
    rec.close()
    assert [m.data for m in read_messages(tmp_path / "f.mcap", strict=True) if m.topic == "/slow"] == [
        b'{"i":%d}' % i for i in range(20)
    ]


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=9, max_size=9))
def test_recorded_bus_states_read_back_to_the_identical_doubles(values):
    """What replay feeds the agents is bit for bit what they received in flight."""
    state = NeighbourState(np.array(values[:3]), np.array(values[3:6]), np.array(values[6:]), values[0])
    back = json.loads(json.dumps(neighbour_json(state), separators=(",", ":")))
    for key in ("pos_m", "vel_m_s", "u_m_s2"):
        assert np.array_equal(np.array(back[key]).view(np.int64), getattr(state, key).view(np.int64))
