import json
import os
import pickle
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common

from gcs.agents.controllers import AgentOutput
from gcs.agents.kinematics import Kinematics, NeighbourState
from gcs.flight.formation_step import TickResult
from gcs.record.channels import pack_tick, tick_messages
from gcs.record.reader import RecordingTruncated, read_messages, read_metadata
from gcs.record.recorder import SHIP_ITEMS, FlightRecorder, RecordingError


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


def slow(i):
    time.sleep(0.05)
    return [("/slow", "gcs.Slow", {"type": "object"}, i * 0.02, {"i": i})]


def test_a_slow_writer_never_holds_up_the_caller(tmp_path):
    """The loop only queues: builds that take 50 ms each in the writer process cost it nothing."""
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


def test_a_stalled_writer_never_holds_up_the_caller_and_loses_nothing(tmp_path):
    """The pipe full and the writer stopped: the batches wait in memory, the caller goes on."""
    rec = FlightRecorder(tmp_path / "f.mcap", {}, {})
    sent = frames(1)[0] * 20  # ~0.4 KB a frame, so 20 000 of them overfill the 1 MiB pipe
    os.kill(rec._proc.pid, signal.SIGSTOP)
    try:
        started = time.perf_counter()
        for i in range(20000):
            rec.raw("l0", "tx", i * 0.001, sent)
            if i % 100 == 0:
                rec.flush()
        assert time.perf_counter() - started < 2.0
        assert rec._pending  # not all of it went into the pipe
    finally:
        os.kill(rec._proc.pid, signal.SIGCONT)
    rec.close()
    assert rec.counts == {"/mavlink/l0/tx": 20000}


def broken(i):
    if i == 1:
        raise ValueError("no such field")
    return [("/ok", "gcs.Ok", {"type": "object"}, 0.0, {"i": i})]


def test_bad_messages_are_reported_after_close_and_the_rest_is_written(tmp_path, caplog):
    rec = FlightRecorder(tmp_path / "f.mcap", {}, {})
    for i in range(3):
        rec.submit(broken, i)
    rec.submit(lambda: [])  # cannot cross to the writer process
    rec.json("/bad", "gcs.Bad", {"type": "object"}, 0.0, {"x": object()})  # not JSON
    rec.close()
    assert rec.counts == {"/ok": 2}
    assert [e.split(":")[0] for e in rec.errors] == [
        "test_bad_messages_are_reported_after_close_and_the_rest_is_written.<locals>.<lambda>",
        "broken",
        "/bad",
    ]
    assert "ValueError: no such field" in rec.errors[1]
    assert "3 messages could not be recorded" in caplog.text
    assert [m.topic for m in read_messages(tmp_path / "f.mcap", strict=True)] == ["/ok", "/ok"]


def test_a_full_disk_fails_close_with_the_reason(tmp_path):
    rec = FlightRecorder(Path("/dev/full"), {}, {})
    for i, raw in enumerate(frames(5000)):
        rec.raw("l0", "rx", i * 0.001, raw)
    with pytest.raises(RecordingError, match="No space left on device"):
        rec.close()


def test_a_killed_writer_is_reported_and_the_caller_goes_on(tmp_path, caplog):
    rec = FlightRecorder(tmp_path / "f.mcap", {}, {})
    rec._proc.kill()
    rec._proc.wait()
    for i, raw in enumerate(frames(3 * SHIP_ITEMS)):  # ships batches into a closed pipe
        rec.raw("l0", "rx", i * 0.001, raw)
    assert "writer process of" in caplog.text and "has ended" in caplog.text
    with pytest.raises(RecordingError, match="writer died"):
        rec.close()


def _ignores(pid: int, *signals: int) -> bool:
    line = next(x for x in Path(f"/proc/{pid}/status").read_text().splitlines() if x.startswith("SigIgn:"))
    mask = int(line.split()[1], 16)
    return all(mask >> (sig - 1) & 1 for sig in signals)


def test_the_writer_is_out_of_reach_of_ctrl_c_and_closes_when_told(tmp_path):
    """A terminal's Ctrl-C goes to the flight, which lands the fleet and then closes the file."""
    rec = FlightRecorder(tmp_path / "f.mcap", {}, {})
    pid = rec._proc.pid
    assert os.getsid(pid) == pid  # its own session: the terminal's signals do not reach it
    deadline = time.monotonic() + 30
    while not _ignores(pid, signal.SIGINT, signal.SIGTERM):  # set once it has started
        assert time.monotonic() < deadline
        time.sleep(0.05)
    for sig in (signal.SIGINT, signal.SIGTERM):  # sent to it directly, they change nothing
        os.kill(pid, sig)
    for i, raw in enumerate(frames(100)):
        rec.raw("l0", "rx", i * 0.02, raw)
    rec.close()
    assert rec._proc.returncode == 0
    assert rec.counts == {"/mavlink/l0/rx": 100}
    assert len(list(read_messages(tmp_path / "f.mcap", strict=True))) == 100


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=13, max_size=13))
def test_recorded_tick_values_read_back_to_the_identical_doubles(values):
    """What replay feeds the agents is bit for bit what they had in flight, through the pickle
    to the writer process and the JSON."""
    v = np.array(values)
    state = NeighbourState(v[:3], v[3:6], v[6:9], values[9], stale=False)
    out = AgentOutput(v[3:6], {"alpha": v[:9].reshape(3, 3), "beta": values[10], "saturated": True})
    tick = TickResult(
        own={"f1": Kinematics(v[:3], v[6:9])}, seen={"f1": {"l1": state}}, outputs={"f1": out},
        q_wxyz={"f1": v[9:13]}, thrust={"f1": values[11]}, limited={"f1": False},
    )  # fmt: skip
    packed = pickle.loads(pickle.dumps(pack_tick(tick), protocol=pickle.HIGHEST_PROTOCOL))
    msgs = {
        m[0]: json.loads(json.dumps(m[4], separators=(",", ":"))) for m in tick_messages(1.0, 0.5, packed)
    }
    control, bus, setpoint = msgs["/agent/f1/control"], msgs["/agent/f1/bus"], msgs["/agent/f1/setpoint"]

    def same(a, b):
        return np.array_equal(np.asarray(a, dtype=float).view(np.int64), np.asarray(b).view(np.int64))

    assert (
        same(control["pos_m"], v[:3]) and same(control["vel_m_s"], v[6:9]) and same(control["u_m_s2"], v[3:6])
    )
    assert same(control["internals"]["alpha"], out.internals["alpha"])
    assert list(control["internals"]) == ["alpha", "beta", "saturated"] and control["saturated"] is True
    assert same(control["internals"]["beta"], values[10])
    received = bus["received"]["l1"]
    for key in ("pos_m", "vel_m_s", "u_m_s2"):
        assert same(received[key], getattr(state, key))
    assert same(received["stamp_s"], values[9]) and received["stale"] is False
    assert same(setpoint["q_wxyz"], v[9:13]) and same(setpoint["thrust"], values[11])
    assert setpoint["batch_index"] == 0 and setpoint["batch_size"] == 1


def test_measurements_carried_to_the_tick_are_recorded_only_where_they_were_carried():
    """The live figures of merit judge each aircraft where its measurement was carried to the
    tick (by its sample age); the record keeps that, so `gcs report` judges the same states."""
    import jsonschema

    from gcs.record import schemas
    from gcs.replay.ticks import _agent

    measured = {"l1": Kinematics(np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.0, 0.0]))}
    carried = {"l1": Kinematics(np.array([1.01, 2.0, 3.0]), np.array([0.5, 0.0, 0.0]))}
    out = AgentOutput(np.zeros(3), {})

    def control(at_tick):
        tick = TickResult(
            own=measured, seen={"l1": {}}, outputs={"l1": out}, q_wxyz={"l1": np.array([1.0, 0, 0, 0])},
            thrust={"l1": 0.5}, limited={"l1": False}, measured=measured, at_tick=at_tick,
            sample_age_s={"l1": 0.02},
        )  # fmt: skip
        msgs = {m[0]: m for m in tick_messages(1.0, 0.5, pack_tick(tick))}
        jsonschema.validate(msgs["/agent/l1/control"][4], schemas.AGENT_CONTROL)
        parts = {"control": msgs["/agent/l1/control"][4], "bus": msgs["/agent/l1/bus"][4],
                 "setpoint": msgs["/agent/l1/setpoint"][4]}  # fmt: skip
        return parts["control"], _agent("l1", parts)[2]

    recorded, read = control(carried)
    assert recorded["at_tick_pos_m"] == [1.01, 2.0, 3.0] and recorded["pos_m"] == [1.0, 2.0, 3.0]
    assert read.at_tick is not None and read.at_tick.pos_m.tolist() == [1.01, 2.0, 3.0]
    recorded, read = control(measured)  # nothing carried (lockstep): the measurements themselves
    assert "at_tick_pos_m" not in recorded and read.at_tick is None
