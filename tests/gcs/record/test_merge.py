"""Merging a distributed flight's per-agent recordings into one flight record.

A recorded one-process lockstep flight is split into the files its agents would each have
recorded (`split_by_aircraft`, the contract for the agent's recorder), merged back, and the
merged file must replay exactly and be the original flight again for the report and per topic.
"""

from __future__ import annotations

import itertools
import json
import shutil
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from recording_kit import MISSION, lockstep_recording

from gcs.control.hierarchy import build_hierarchy
from gcs.control.setpoint import attitude_setpoint, thrust_limits
from gcs.flight.fence_watch import mission_fence
from gcs.flight.separation_stage import SeparationGuard, guard_tick
from gcs.record.foxglove import FleetScene
from gcs.record.merge import MergeError, merge_recordings
from gcs.record.reader import read_messages, read_metadata
from gcs.record.writer import CHUNK_BYTES
from gcs.replay.engine import replay
from gcs.replay.recorded import open_recording
from gcs.replay.ticks import read_ticks
from gcs.report.flight_data import load_flight

NAMES = MISSION.agent_names  # the fleet's order: the original's setpoint rows
SCENE_TOPICS = ("/tf", "/formation")


# --- what an agent process records: the split -----------------------------------------------
class PartWriter:
    """An MCAP written as FlightRecorder writes one (chunk size, zstd, channels on first use)."""

    def __init__(self, path: Path, metadata: dict[str, str], attachments: list[Any]) -> None:
        self._file = path.open("wb")
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="formation-gcs")
        self._writer.add_metadata("flight", metadata)
        for a in attachments:
            self._writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}

    def write(self, channel: Any, schema: Any, log_time: int, data: bytes) -> None:
        """A message on `channel` (topic, message_encoding, metadata), as mcap's reader gives it."""
        topic = channel.topic
        if topic not in self._channels:
            schema_id = 0
            if schema is not None:
                if schema.name not in self._schemas:
                    self._schemas[schema.name] = self._writer.register_schema(
                        schema.name, schema.encoding, schema.data
                    )
                schema_id = self._schemas[schema.name]
            self._channels[topic] = self._writer.register_channel(
                topic, channel.message_encoding, schema_id, channel.metadata
            )
        self._writer.add_message(self._channels[topic], log_time=log_time, data=data, publish_time=log_time)

    def write_json(self, topic: str, name: str, schema: dict[str, Any], log_time: int, obj: Any) -> None:
        json_schema = SimpleNamespace(name=name, encoding="jsonschema", data=json.dumps(schema).encode())
        channel = SimpleNamespace(topic=topic, message_encoding="json", metadata={})
        self.write(channel, json_schema, log_time, _json(obj))

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


def _json(obj: Any) -> bytes:
    return json.dumps(obj, separators=(",", ":")).encode()


def _owner(topic: str) -> str:
    """The aircraft of a per-aircraft topic: /mavlink/<v>/rx|tx, /vehicle/<v>/..., /agent/<v>/..."""
    root, name = topic.split("/")[1:3]
    assert root in ("mavlink", "vehicle", "agent") and name in NAMES, f"the split does not know {topic}"
    return name


def commands_alone(
    original: Path,
) -> dict[tuple[str, float], tuple[dict[str, Any], dict[str, Any], dict[str, Any]]]:
    """Per (agent, tick t_s): what its own process computes alone from the recorded inputs, as
    changes to its control and setpoint messages.

    The laws and the attitude mapping give a row alone what they gave it batched (the flight
    computed them batched). The guard does not quite: alone, an aircraft's QP has the tick's
    other aircraft as peers (`gcs agent`: those that published the tick, in mission order),
    and its Δu can differ in the last bit from the fleet's joint guard. So Δu and the setpoint
    are computed here as the agent computes them.
    """
    flight = open_recording(original)
    mission = flight.mission
    pairs = flight.metadata.get("separation_guard", "on" if mission.safety.separation_guard else "off")
    fence = mission_fence(mission) if mission.geofence.bend else None
    drag, upsilon = mission.vehicle.drag_per_mass_1_s, mission.follower_gains.upsilon
    guard = SeparationGuard(mission.safety, drag, upsilon, fence, separation=pairs == "on").params
    limits = thrust_limits(mission.vehicle)
    out = {}
    for tick in read_ticks(original):
        own = {a.name: a.own for a in tick.agents}
        for a in tick.agents:
            control: dict[str, Any] = {}
            bus: dict[str, Any] = {}
            sent = a.u_m_s2
            if a.guard_m_s2 is not None:
                peers = {n: own[n] for n in mission.agent_names if n != a.name and n in own}
                delta = guard_tick(guard, {a.name: a.own}, {a.name: a.u_m_s2}, peers).delta_m_s2[0]
                sent, control["guard_m_s2"] = sent + delta, delta.tolist()
                bus["guard_peers"] = {n: {"pos_m": k.pos_m.tolist(), "vel_m_s": k.vel_m_s.tolist()}
                                      for n, k in peers.items()}  # fmt: skip
            if a.disturbance_m_s2 is not None:
                sent = sent - a.disturbance_m_s2
            q, thrust, limited = attitude_setpoint(sent[None, :], mission.yaw_ned_rad, limits)
            setpoint = {"q_wxyz": q[0].tolist(), "thrust": float(thrust[0]), "limited": bool(limited[0])}
            out[a.name, tick.t_s] = control, setpoint, bus
    return out


def split_by_aircraft(original: Path, folder: Path) -> list[Path]:
    """What each agent process of a distributed flight records, made from a one-process flight.

    Per aircraft `<name>.mcap`: the flight metadata plus `aircraft` = its name and its own
    `command_line`, the mission.toml attachment; its own /mavlink/<name>/rx|tx,
    /vehicle/<name>/telemetry and /agent/<name>/control|bus|setpoint, as computed alone
    (`commands_alone`; setpoints batch_index 0, batch_size 1); the events naming it, and in the
    first part those naming no one; its own Foxglove scene at the original's scene instants
    (FleetScene of its own pose only: /vehicle/<name>/pose, /tf, /formation); and its own
    /flight/summary (the flight's, with only its own link counters). A topic the split does
    not know fails it.
    """
    folder.mkdir(parents=True, exist_ok=True)
    alone = commands_alone(original)
    scene = FleetScene(MISSION.exogenous.name, build_hierarchy(MISSION))
    with original.open("rb") as f:
        reader = make_reader(f)
        flight = next(m.metadata for m in reader.iter_metadata() if m.name == "flight")
        attachments = list(reader.iter_attachments())
        paths = {n: folder / f"{n}.mcap" for n in NAMES}
        parts = {
            n: PartWriter(paths[n], {**flight, "aircraft": n, "command_line": f"gcs agent {n}"}, attachments)
            for n in NAMES
        }
        own_pose: dict[str, tuple[Any, Any]] = {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            topic, t = channel.topic, msg.log_time
            if topic == "/events":
                vehicle = json.loads(msg.data)["vehicle"]
                parts[vehicle if vehicle in parts else NAMES[0]].write(channel, schema, t, msg.data)
            elif topic == "/flight/summary":
                summary = json.loads(msg.data)
                for n, part in parts.items():
                    own = {**summary, "messages": {n: summary["messages"][n]}}
                    part.write(channel, schema, t, _json(own))
            elif topic in SCENE_TOPICS or topic.endswith("/pose"):
                if topic == "/formation":  # the instant the flight drew: each agent draws itself
                    for n, part in parts.items():
                        mine = {n: own_pose[n]} if n in own_pose else {}
                        for s_topic, s_name, s_schema, _, obj in scene.messages(t / 1e9, mine):
                            part.write_json(s_topic, s_name, s_schema, t, obj)
            else:
                name = _owner(topic)
                data = msg.data
                if topic.endswith("/setpoint"):  # computed alone: one row of one
                    obj = json.loads(data)
                    setpoint = alone[name, obj["t_s"]][1]
                    data = _json({**obj, **setpoint, "batch_index": 0, "batch_size": 1})
                elif topic.endswith("/control"):
                    obj = json.loads(data)
                    data = _json({**obj, **alone[name, obj["t_s"]][0]})
                elif topic.endswith("/bus"):  # the agent records whom its guard kept clear of
                    obj = json.loads(data)
                    data = _json({**obj, **alone[name, obj["t_s"]][2]})
                elif topic.endswith("/telemetry"):
                    tel = json.loads(data)
                    if tel["pos_ned_m"] is not None and tel["q_wxyz"] is not None:
                        own_pose[name] = (tel["pos_ned_m"], tel["q_wxyz"])
                    else:
                        own_pose.pop(name, None)
                parts[name].write(channel, schema, t, data)
    for part in parts.values():
        part.close()
    return [paths[n] for n in NAMES]


def rewritten(
    src: Path, dst: Path, metadata: dict[str, str] | None = None, toml: bytes | None = None
) -> Path:
    """A copy of a part with its flight metadata or its mission.toml changed."""
    with src.open("rb") as f:
        reader = make_reader(f)
        flight = next(m.metadata for m in reader.iter_metadata() if m.name == "flight")
        attachments = [
            a if toml is None or a.name != "mission.toml" else _with_data(a, toml)
            for a in reader.iter_attachments()
        ]
        out = PartWriter(dst, {**flight, **(metadata or {})}, attachments)
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            out.write(channel, schema, msg.log_time, msg.data)
    out.close()
    return dst


def _with_data(attachment: Any, data: bytes) -> Any:
    attachment.data = data
    return attachment


# --- fixtures ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def original() -> Path:
    return lockstep_recording()[0]


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("merge")


@pytest.fixture(scope="module")
def parts(original, folder) -> list[Path]:
    return split_by_aircraft(original, folder / "parts")


@pytest.fixture(scope="module")
def recorded_summary(original) -> dict[str, Any]:
    return json.loads(next(m.data for m in read_messages(original) if m.topic == "/flight/summary"))


SUPERVISOR = {"command_line": "supervisor", "seed": "7", "distributed": str(len(NAMES))}


@pytest.fixture(scope="module")
def merged(parts, folder, recorded_summary):
    out = folder / "merged.mcap"
    return out, merge_recordings(parts, out, summary=recorded_summary, extra_metadata=SUPERVISOR)


@pytest.fixture(scope="module")
def parts_messages(parts) -> dict[str, list[tuple[int, bytes]]]:
    """Every part's messages per topic (each per-aircraft topic is in one part only)."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    for path in parts:
        for topic, messages in by_topic(path).items():
            out.setdefault(topic, []).extend(messages)
    return out


@pytest.fixture(scope="module")
def original_messages(original) -> dict[str, list[tuple[int, bytes]]]:
    return by_topic(original)


@pytest.fixture(scope="module")
def merged_messages(merged) -> dict[str, list[tuple[int, bytes]]]:
    return by_topic(merged[0])


def by_topic(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, bytes) of every message, per topic in file order."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    for m in read_messages(path, strict=True):
        out.setdefault(m.topic, []).append((m.log_time_ns, m.data))
    return out


def counted(messages: dict[str, list[tuple[int, bytes]]]) -> dict[str, int]:
    return {topic: len(m) for topic, m in messages.items()}


def topic_counts(path: Path) -> Counter[str]:
    return Counter(m.topic for m in read_messages(path))


# --- the split is what an agent records -------------------------------------------------------
def test_each_part_holds_its_own_aircraft_only_with_setpoints_computed_alone(parts):
    for name, path in zip(NAMES, parts, strict=True):
        own = {t for t in topic_counts(path) if t.split("/")[1] in ("mavlink", "vehicle", "agent")}
        assert own and {t.split("/")[2] for t in own} == {name}, path
        assert read_metadata(path)["flight"]["aircraft"] == name
        for m in read_messages(path):
            decoded = m.topic in ("/formation", "/events") or m.topic.endswith("/setpoint")
            obj = json.loads(m.data) if decoded else None
            if m.topic.endswith("/setpoint"):
                assert (obj["batch_index"], obj["batch_size"]) == (0, 1)
            elif m.topic == "/formation":
                assert [t["text"] for t in obj["entities"][0]["texts"]] in ([], [name])
            elif m.topic == "/events" and path != parts[0]:
                assert obj["vehicle"] == name


def test_computed_alone_the_commands_are_the_flights_but_for_the_guards_last_bit(
    original_messages, parts_messages
):
    """The laws' u alone is the batched u bit for bit; Δu of the guard alone against its peers
    (and the setpoint after it) may differ in the last bit from the joint guard's, rarely."""
    rounded = compared = 0
    for name in NAMES:
        for kind in ("control", "setpoint"):
            topic = f"/agent/{name}/{kind}"
            for (t0, flown), (t1, alone) in zip(original_messages[topic], parts_messages[topic], strict=True):
                a, b = json.loads(flown), json.loads(alone)
                assert t0 == t1 and a["t_s"] == b["t_s"]
                keys = ("guard_m_s2",) if kind == "control" else ("q_wxyz", "thrust")
                if kind == "control":
                    assert a["u_m_s2"] == b["u_m_s2"] and a["internals"] == b["internals"]
                else:
                    assert a["limited"] == b["limited"]
                differs = [k for k in keys if a.get(k) != b.get(k)]
                rounded += bool(differs)
                compared += 1
                for k in differs:  # the last bit: 1e-15, or one unit in the last place of the larger
                    x, y = np.asarray(a[k], dtype=float), np.asarray(b[k], dtype=float)
                    bound = np.maximum(1e-15, np.spacing(np.maximum(np.abs(x), np.abs(y))))
                    assert (np.abs(x - y) <= bound).all(), (topic, a["t_s"], k, x - y)
    assert compared == 2 * len(NAMES) * len(lockstep_recording()[1].trace.t_s)
    assert rounded <= compared // 100


# --- the merged file is the flight ------------------------------------------------------------
def test_the_merged_flight_replays_bit_for_bit_each_agent_alone(merged):
    result = replay(merged[0])
    assert result.ticks == len(lockstep_recording()[1].trace.t_s) > 100
    assert set(result.vehicles) == set(NAMES) and result.truncated is None
    for name, d in result.vehicles.items():
        assert d.ticks == result.ticks and d.largest == 0.0, name
    assert result.flight.law == "finite-time" and result.flight.metadata["mission"] == MISSION.name
    assert all(tick.separate for tick in read_ticks(merged[0]))  # replayed as agents alone, with peers


def test_every_topic_holds_its_messages_as_recorded(original_messages, parts_messages, merged_messages):
    """The same log times and bytes per topic: per aircraft as its part recorded them, events
    as the flight recorded them, the summary as given and the scene redrawn as the
    one-process flight drew it; and as many messages of every topic as the flight had."""
    before, after = original_messages, merged_messages
    assert set(after) == set(before) and counted(after) == counted(before)
    for topic, messages in after.items():
        if topic == "/events":  # same-instant events of several parts come in part order
            assert sorted(messages) == sorted(before[topic])
        elif topic in (*SCENE_TOPICS, "/flight/summary") or topic.endswith("/pose"):
            assert messages == before[topic], topic
        else:
            assert messages == parts_messages[topic], topic


def test_log_times_never_go_back_and_ties_keep_part_order(merged):
    stamped = [(m.log_time_ns, _part_of(m)) for m in read_messages(merged[0], strict=True)]
    assert len(stamped) > 100_000 and all(a[0] <= b[0] for a, b in itertools.pairwise(stamped))
    from_parts = [(t, part) for t, part in stamped if part is not None]
    ties = [(a, b) for a, b in itertools.pairwise(from_parts) if a[0] == b[0]]
    assert len(ties) > 10_000 and all(a[1] <= b[1] for a, b in ties)


def _part_of(m: Any) -> int | None:
    """The part a merged message came from (split_by_aircraft's routing); None: the merge's own."""
    if m.topic == "/events":
        vehicle = json.loads(m.data)["vehicle"]
        return NAMES.index(vehicle) if vehicle in NAMES else 0
    if m.topic in (*SCENE_TOPICS, "/flight/summary") or m.topic.endswith("/pose"):
        return None
    return NAMES.index(_owner(m.topic))


def test_the_report_reads_the_merged_flight_as_the_original(original, merged):
    want, got = load_flight(original), load_flight(merged[0])
    assert got.truncated is None and len(got.events) == len(want.events)
    assert {k: v for k, v in got.summary.items() if k != "log"} == {
        k: v for k, v in want.summary.items() if k != "log"
    }
    assert np.array_equal(got.trace.t_s, want.trace.t_s)


def test_the_merge_report_and_metadata_say_what_was_combined(original, parts, merged, merged_messages):
    out, report = merged
    assert report.out == out and report.truncated == ()
    for part, path in zip(report.parts, parts, strict=True):
        assert part.path == path and part.messages == sum(topic_counts(path).values()) and part.reordered == 0
        assert part.summary is not None and set(part.summary["messages"]) == {path.stem}
    assert report.topics == counted(merged_messages)
    assert report.dropped["/flight/summary"] == len(NAMES)
    assert report.dropped["/formation"] == len(NAMES) * report.topics["/formation"]
    meta = read_metadata(out)
    assert meta["flight"] == {**read_metadata(original)["flight"], **SUPERVISOR}  # the supervisor's seed
    assert report.per_part_fields == ("command_line", "aircraft")
    assert meta["merge"]["parts"] == str(len(NAMES)) and meta["merge"]["part4.aircraft"] == "f1"
    assert meta["merge"]["part0.file"] == "l0.mcap" and meta["merge"]["part0.command_line"] == "gcs agent l0"


# --- what is refused, what is tolerated ------------------------------------------------------
def test_a_part_of_another_flight_is_refused_naming_it_and_the_field(parts, tmp_path):
    other = rewritten(parts[2], tmp_path / "l2-other.mcap", metadata={"mission": "square"})
    with pytest.raises(MergeError, match=r"l2-other\.mcap: flight metadata 'mission' is 'square'"):
        merge_recordings([*parts[:2], other, *parts[3:]], tmp_path / "m.mcap")
    edited = (MISSION_TOML := Path(MISSION.source).read_bytes()) + b"\n# edited\n"
    assert edited != MISSION_TOML
    toml = rewritten(parts[5], tmp_path / "f2-toml.mcap", toml=edited)
    with pytest.raises(MergeError, match=r"f2-toml\.mcap: its mission\.toml differs"):
        merge_recordings([*parts[:5], toml, *parts[6:]], tmp_path / "m.mcap")
    assert list(tmp_path.glob("m.mcap*")) == []


def test_two_agents_for_one_aircraft_are_refused(parts, tmp_path):
    twin = shutil.copy(parts[1], tmp_path / "l1-again.mcap")
    with pytest.raises(MergeError, match=r"/l1/.* in both .*l1\.mcap and .*l1-again\.mcap: two agents"):
        merge_recordings([*parts, twin], tmp_path / "m.mcap")
    assert list(tmp_path.glob("m.mcap*")) == []  # no half-written file left behind


def test_a_cut_part_is_merged_up_to_its_cut(original_messages, parts, tmp_path):
    index = NAMES.index("f3")
    data = parts[index].read_bytes()
    cut = tmp_path / "f3.mcap"
    cut.write_bytes(data[: len(data) // 2])  # the agent process killed mid-flight
    out = tmp_path / "m.mcap"
    report = merge_recordings([*parts[:index], cut, *parts[index + 1 :]], out)
    [part] = report.truncated
    readable = topic_counts(cut)
    assert part.path == cut and part.truncated and part.messages == sum(readable.values()) > 0
    merged, whole = topic_counts(out), counted(original_messages)
    for topic, n in whole.items():
        if "/f3/" in topic and not topic.endswith("/pose"):
            assert merged[topic] == readable[topic] < n, topic
        elif topic.split("/")[1] in ("mavlink", "agent") or topic.endswith("/telemetry"):
            assert merged[topic] == n, topic
    assert "/flight/summary" not in merged  # none given: the parts' are dropped, not kept
    last_scene = json.loads([m for m in read_messages(out) if m.topic == "/formation"][-1].data)
    drawn = [t["text"] for t in last_scene["entities"][0]["texts"]]
    assert "f3" not in drawn and len(drawn) == len(NAMES) - 1  # not frozen where its file ends
    result = replay(out)
    f3 = result.vehicles["f3"]
    assert 0 < f3.ticks < result.ticks and result.truncated is None
    cut_tau = _last_tau(cut, "f3")
    for name, d in result.vehicles.items():  # exact up to the cut (after it, see the report)
        assert d.first_diverged_tau_s is None or d.first_diverged_tau_s > cut_tau, name


def _last_tau(path: Path, name: str) -> float:
    return max(_taus(path, f"/agent/{name}/control"))


def _taus(path: Path, topic: str) -> Iterator[float]:
    for m in read_messages(path):
        if m.topic == topic:
            yield json.loads(m.data)["tau_s"]


def test_a_part_cut_before_its_header_is_reported_not_fatal(parts, tmp_path):
    """An agent killed as it started leaves an empty or header-less file: the others still merge."""
    empty, headless = tmp_path / "f6.mcap", tmp_path / "f7.mcap"
    empty.write_bytes(b"")
    headless.write_bytes(parts[-1].read_bytes()[:40])
    out = tmp_path / "m.mcap"
    report = merge_recordings([parts[0], empty, parts[1], headless], out)
    assert [p.path for p in report.parts] == [parts[0], empty, parts[1], headless]
    assert [p.path for p in report.truncated] == [empty, headless]
    for p in report.truncated:
        assert p.messages == 0 and p.truncated.startswith("cut before its header was written")
    owners = {t.split("/")[2] for t in report.topics if t.split("/")[1] in ("mavlink", "agent")}
    assert owners == {"l0", "l1"} and read_metadata(out)["merge"]["parts"] == "2"
    with pytest.raises(MergeError, match="every part was cut before its header"):
        merge_recordings([empty, headless], tmp_path / "none.mcap")
