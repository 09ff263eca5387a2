"""A recorded lockstep flight read back: raw frames, decoded channels, schemas, events, kills."""

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common
from recording_kit import MISSION, lockstep_recording

from gcs.record.reader import RecordingTruncated, read_messages, read_topic


@pytest.fixture(scope="module")
def flight():
    return lockstep_recording()


@pytest.fixture(scope="module")
def decoded(flight):
    """(topic, schema name, schema, message) of every JSON message, read with the mcap library."""
    out, parsed = [], {}
    with flight[0].open("rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages():
            if channel.message_encoding == "json":
                if schema.id not in parsed:
                    parsed[schema.id] = json.loads(schema.data)
                out.append((channel.topic, schema.name, parsed[schema.id], json.loads(msg.data)))
    return out


def test_raw_frame_counts_per_channel_match_the_link_counters(flight):
    path, result = flight
    counts = Counter(m.topic for m in read_messages(path, strict=True))
    for name in MISSION.agent_names:
        assert counts[f"/mavlink/{name}/tx"] == result.messages[name]["sent"] > 0
        assert counts[f"/mavlink/{name}/rx"] == result.messages[name]["received"] > 0


def test_raw_frames_decode_with_pymavlink_and_name_their_dialect(flight):
    path, _ = flight
    types: dict[str, Counter] = {"rx": Counter(), "tx": Counter()}
    with path.open("rb") as f:
        for _, channel, msg in make_reader(f).iter_messages(topics=["/mavlink/l1/rx", "/mavlink/l1/tx"]):
            assert channel.metadata == {"dialect": "common", "mavlink": "2"}
            decoded = common.MAVLink(None).parse_char(msg.data)
            assert decoded is not None and decoded.get_msgbuf() == msg.data
            types[channel.topic.rsplit("/", 1)[1]][decoded.get_type()] += 1
    assert types["rx"]["LOCAL_POSITION_NED"] > 0 and types["rx"]["HEARTBEAT"] > 0
    assert types["tx"]["SET_ATTITUDE_TARGET"] > 0 and types["tx"]["COMMAND_LONG"] > 0


def test_every_json_message_validates_against_its_channel_schema(decoded):
    validators = {}
    for topic, name, schema, obj in decoded:
        if name not in validators:
            validators[name] = jsonschema.Draft202012Validator(schema)
        if not validators[name].is_valid(obj):
            pytest.fail(f"{topic} ({name}): {next(validators[name].iter_errors(obj)).message}")
    names = set(validators)
    assert {"foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.PoseInFrame"} <= names
    assert {"gcs.AgentControl", "gcs.BusInbox", "gcs.AttitudeSetpoint", "gcs.VehicleTelemetry"} <= names


def test_a_bad_message_fails_its_schema(decoded):
    """The schemas are strict enough to catch a wrong field (so the test above can fail)."""
    _, _, schema, obj = next(d for d in decoded if d[1] == "gcs.AttitudeSetpoint")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**obj, "q_wxyz": [1.0, 0.0, 0.0]}, schema)


def test_the_summary_records_every_link_counter_of_every_vehicle(flight, decoded):
    _, result = flight
    [(_, _, schema, summary)] = [d for d in decoded if d[0] == "/flight/summary"]
    assert summary["messages"] == result.messages and set(summary["messages"]) == set(MISSION.agent_names)
    for counts in summary["messages"].values():
        assert set(counts) == {"sent", "received", "lost", "reordered", "duplicated", "stale", "bad"}
    l1 = summary["messages"]["l1"]
    for broken in ({k: v for k, v in l1.items() if k != "stale"}, {**l1, "reordered": -1}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate({**summary, "messages": {"l1": broken}}, schema)


def test_every_tick_records_each_agents_inputs_outputs_and_setpoint(flight, decoded):
    _, result = flight
    ticks = len(result.trace.t_s)
    per_topic = Counter(topic for topic, *_ in decoded)
    for name in MISSION.agent_names:
        for part in ("control", "bus", "setpoint"):
            assert per_topic[f"/agent/{name}/{part}"] == ticks
    follower = next(o for t, _, _, o in decoded if t == "/agent/f1/control")["internals"]
    assert {"alpha", "beta", "eta_m_s", "e_fl_m_s", "u_raw_m_s2", "saturated"} <= set(follower)
    leader_inbox = next(o for t, _, _, o in decoded if t == "/agent/l1/bus")["received"]
    assert "l0" in leader_inbox and set(leader_inbox["l0"]) >= {"pos_m", "vel_m_s", "u_m_s2", "stale"}


def test_events_trace_the_flight_from_discovery_to_landing(decoded):
    events = [o for t, _, _, o in decoded if t == "/events"]
    kinds = Counter(e["kind"] for e in events)
    assert kinds["mission_start"] == 1 and kinds["land"] == 1
    assert kinds["armed"] == kinds["disarmed"] == len(MISSION.agent_names)
    assert kinds["objectives_met"] + kinds["objective_failed"] >= 1
    l1 = [e["detail"].split(" -> ")[-1] for e in events if e["kind"] == "phase" and e["vehicle"] == "l1"]
    # l1 ends the mission 1 m above l0: it moves aside ("clearing") before it lands
    expected = ("discover", "configure", "arm", "takeoff", "goto_start", "ready", "mission", "clearing")
    expected += ("landing", "done")
    assert tuple(l1) == expected


def test_foxglove_scene_draws_the_fleet_and_the_leaders_triangle(decoded):
    # the first scene once every vehicle is placed in the mission frame (EKF origins known)
    scene = next(o for t, _, _, o in decoded if t == "/formation" and len(o["entities"][0]["spheres"]) == 11)
    entity = scene["entities"][0]
    assert len(entity["spheres"]) == len(MISSION.agent_names)
    assert entity["lines"][0]["type"] == 1 and len(entity["lines"][0]["points"]) == len(MISSION.leaders)
    tf = next(o for t, _, _, o in decoded if t == "/tf" and len(o["transforms"]) == 11)
    assert {x["child_frame_id"] for x in tf["transforms"]} == set(MISSION.agent_names)


def test_a_file_cut_mid_way_reads_up_to_the_cut_with_a_clear_message(flight, tmp_path):
    data = flight[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    total = sum(1 for _ in read_messages(flight[0], strict=True))
    assert 0 < sum(1 for _ in read_messages(cut)) < total
    clear = r"truncated or corrupt after \d+ messages, the last at t = \d"
    with pytest.raises(RecordingTruncated, match=clear):
        list(read_messages(cut, strict=True))


def test_one_topic_through_the_index_is_the_streams_whole_or_cut(flight, tmp_path):
    """`read_topic` reads /events through the file's index; cut off, the file has none and is
    streamed to the cut: the same messages in the same order either way."""
    whole = flight[0]
    streamed = [(m.log_time_ns, m.data) for m in read_messages(whole) if m.topic == "/events"]
    assert streamed and [(m.log_time_ns, m.data) for m in read_topic(whole, "/events")] == streamed
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    before_cut = [(m.log_time_ns, m.data) for m in read_messages(cut) if m.topic == "/events"]
    assert [(m.log_time_ns, m.data) for m in read_topic(cut, "/events")] == before_cut


def _killed_mid_flight(path: Path, writer_too: bool) -> int:
    """Fly the kit, SIGKILL it (and, `writer_too`, its writer process) once a few chunks are
    on disk; the writer's pid."""
    kit = Path(__file__).with_name("recording_kit.py")
    proc = subprocess.Popen([sys.executable, str(kit), str(path), "30"], cwd=path.parent)
    writer = None
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (not path.exists() or path.stat().st_size < 300_000):
            time.sleep(0.2)  # until a few chunks are on disk
        assert proc.poll() is None, "the flight ended before it could be killed"
        (writer,) = _children(proc.pid)
    finally:
        if writer is not None and writer_too:
            os.kill(writer, signal.SIGKILL)  # first, or it might finish the file in between
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    assert _wait_ended(writer, timeout_s=60), "the writer process outlived its flight"
    return writer


def _children(pid: int) -> list[int]:
    return [
        int(c)
        for task in Path(f"/proc/{pid}/task").iterdir()
        for c in (task / "children").read_text().split()
    ]


def _wait_ended(pid: int, timeout_s: float) -> bool:
    """Whether `pid` ended (exited or a zombie) within the timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.05)
    return False


def test_sigkill_of_the_flight_leaves_a_complete_file_finished_by_the_writer(tmp_path):
    """The writer process sees its input end, writes what it received, indexes it and exits."""
    path = tmp_path / "killed.mcap"
    _killed_mid_flight(path, writer_too=False)
    topics = Counter(m.topic for m in read_messages(path, strict=True))  # complete: summary and index
    assert topics["/mavlink/l0/rx"] > 0 and topics["/vehicle/l0/telemetry"] > 0
    assert topics["/flight/summary"] == 0  # the flight never got that far
    with path.open("rb") as f:
        assert make_reader(f).get_summary() is not None


def test_sigkill_of_flight_and_writer_leaves_a_file_readable_up_to_its_last_chunk(tmp_path):
    path = tmp_path / "killed.mcap"
    _killed_mid_flight(path, writer_too=True)
    topics = Counter(m.topic for m in read_messages(path))
    assert topics["/mavlink/l0/rx"] > 0 and topics["/vehicle/l0/telemetry"] > 0
    with pytest.raises(RecordingTruncated):
        list(read_messages(path, strict=True))
