"""Merge the per-agent recordings of a distributed flight into one flight record.

In a distributed flight each agent process records its own MCAP with `FlightRecorder`: the
flight's metadata and mission.toml, its own aircraft's raw MAVLink and telemetry, its own
agent's control, bus and setpoint channels, its own events, a Foxglove scene of its own pose
only, and its own `/flight/summary`. `merge_recordings` makes one file of them that
`gcs replay --check` and `gcs report` read as they read a one-process flight.

Rules:

- Metadata. The "flight" record's fields that define the flight (`FLIGHT_FIELDS`: mission,
  law, clock, seed, software version, autopilot, positioning, link impairment, separation
  guard) must be equal in every part; "absent" counts as a value, so a part that lacks a field
  the others have does not match them. A mismatch raises `MergeError` naming the part and the
  field. Any other field (the process's command line, its aircraft's name) is kept in "flight"
  if every part has the same value. If not, it is left out of "flight" and each part's value
  goes to a "merge" metadata record as `part<i>.<field>`, next to `parts` and `part<i>.file`
  (a part's own "merge" record, if it is itself a merge, is kept as `part<i>/merge`).
  `extra_metadata` is the supervisor's word on the whole flight and goes into "flight" last,
  over the parts' values, defining fields included: an agent flying its aircraft through
  `--connect` records autopilot "connect", but the supervisor knows the fleet it started.
  Each defining field it changes is logged. Other metadata records and attachments are kept
  once if every part that has them agrees, otherwise once per part under `part<i>/<name>`.
- mission.toml must be in every part, byte for byte the same (replay rebuilds the agents from
  it).
- Channels. Every channel keeps its schema, encoding and channel metadata. A topic other than
  the fleet-wide ones (`FLEET_TOPICS`: events, summary, `/tf`, `/formation`) belongs to the
  one part that recorded it. If a second part records it too (two agents for one aircraft),
  the merge raises `MergeError`. A fleet-wide topic must have the same schema in every part.
- Order. Messages are interleaved by log time (heapq.merge: ties keep part order). A part
  recorded out of log-time order (a real-time loop stamps a tick with its start time after
  frames that arrived during it) is first put back in order within a window of
  `REORDER_WINDOW` messages. The output is chunked and indexed as FlightRecorder's files are
  (same chunk size, zstd), and is written to a temporary file that replaces `out` only if the
  merge succeeded.
- Setpoints are kept as recorded. An agent process computes its aircraft's setpoints as one
  batch (batch_index 0 to batch_size − 1; one aircraft: 0 of 1). gcs/replay/ticks.py groups a
  tick's /agent/<name>/control|bus|setpoint messages by `t_s` and cuts them, in the order
  they come, into runs that each start at row 0: one per process (`RecordedTick.batches`). It
  then replays each batch as its process computed it, and the tick's other agents are its
  guard's peers. So the merge must keep each part's messages of a tick together and in order.
  Ordering by log time does that, because a tick's messages all carry the tick's time and ties
  keep part order. Renumbering the rows as one batch would make replay guard them jointly,
  which is not what the agents computed. No part message is re-encoded.
- Events: every part's are kept, in the one `/events` channel, except that a fleet-wide event
  (vehicle null) recorded alike by several parts at one instant (every agent records the
  mission's start and its landing) is kept once.
- Summary: each part's `/flight/summary` is dropped (the report hands them back, for the
  supervisor to build the fleet's). It is replaced by `summary`, if given, at the merged
  file's last log time, where `gcs fly` writes its own, with the objectives' verdicts
  (`failures`) as `gcs fly` records them.
- Scene: the parts' `/vehicle/<name>/pose`, `/tf` and `/formation` are dropped and redrawn
  with `FleetScene` from the merged telemetry. Joining the parts' scene messages instead would
  work only for `/tf` and the poses. The `/formation` lines (the leaders' triangle, each
  follower's link to its leader) need several aircraft's positions, and no part has them. The
  parts' scenes also fall at the same instants only in lockstep. Redrawn, the scene is the
  one a one-process flight draws, byte for byte in lockstep. It is drawn at every instant a
  part drew its own, once every message up to that instant is in, each aircraft at its latest
  telemetry. An aircraft whose part has ended (a process killed) is no longer drawn after its
  last message.
- A part cut off mid-write (its process killed) is merged up to its last readable chunk. Its
  `PartReport.truncated` gives the reason, and a warning is logged. (The file's metadata comes
  before the messages, when no cut is known yet.) A part cut before its header was written
  (no mission.toml: the process died as it started) has nothing to merge. It is left out of
  the metadata rules and reported as cut with no messages, so one such agent does not cost the
  fleet its record.
- Streaming: headers are read first (they come before the first chunk). Messages are then
  read one chunk per part at a time, plus the reorder window.
"""

from __future__ import annotations

import contextlib
import functools
import heapq
import json
import logging
import os
import struct
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, BinaryIO

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from gcs.control.hierarchy import build_hierarchy
from gcs.mission.model import Mission
from gcs.record import events, schemas
from gcs.record.channels import plain
from gcs.record.flight_log import outcome_messages
from gcs.record.foxglove import FleetScene
from gcs.record.writer import CHUNK_BYTES
from gcs.replay.recorded import MISSION_ATTACHMENT, ReplayError, open_recording

log = logging.getLogger(__name__)

FLIGHT_RECORD = "flight"  # the metadata record FlightRecorder writes
MERGE_RECORD = "merge"  # this module's: the parts, and what differed between them
FLIGHT_FIELDS = (
    "mission", "law", "clock", "seed", "software_version", "autopilot", "positioning",
    "link_impairment", "separation_guard",
)  # fmt: skip
SUMMARY_TOPIC = "/flight/summary"  # flight_log.outcome_messages
TF_TOPIC, FORMATION_TOPIC = "/tf", "/formation"  # foxglove.FleetScene, with /vehicle/<name>/pose
FLEET_TOPICS = frozenset({events.TOPIC, SUMMARY_TOPIC, TF_TOPIC, FORMATION_TOPIC})
REORDER_WINDOW = 1024  # messages per part; a real-time tick's lag behind its frames is far less
# What reader.read_messages treats as the end of a cut-off file.
_CUT = (McapError, EOFError, ValueError, KeyError, struct.error)


class MergeError(Exception):
    """The parts are not one flight (or not recordings): nothing was written."""


@dataclass(frozen=True)
class PartReport:
    path: Path
    messages: int  # read from the part, up to its cut if it has one
    last_time_s: float | None
    truncated: str | None  # why reading stopped before the file's end; None for a whole file
    reordered: int  # messages recorded after a later-stamped one, put back in log-time order
    summary: dict[str, Any] | None  # the part's own /flight/summary, which the merge drops


@dataclass(frozen=True)
class MergeReport:
    out: Path
    parts: tuple[PartReport, ...]
    topics: dict[str, int]  # messages written, per topic
    dropped: dict[str, int]  # the parts' messages not written (scenes redrawn, summaries replaced)
    per_part_fields: tuple[str, ...]  # "flight" fields that differed, kept per part in "merge"

    @property
    def truncated(self) -> tuple[PartReport, ...]:
        return tuple(p for p in self.parts if p.truncated is not None)


def merge_recordings(
    parts: Sequence[Path],
    out: Path,
    summary: dict[str, Any] | None = None,
    extra_metadata: dict[str, str] | None = None,
    failures: Sequence[str] | None = None,
) -> MergeReport:
    """Merge per-agent recordings `parts` into one flight record at `out` (rules: module docstring).
    `failures`: with `summary`, the objectives that did not hold, written as `gcs fly` writes its
    outcome (one event each, or one "objectives met")."""
    given = [Path(p) for p in parts]
    _check_paths(given, out)
    headers = [_read_header(p) for p in given]
    unwritten = {h.path: h.cut for h in headers if h.unwritten}
    headers = [h for h in headers if not h.unwritten]
    if not headers:
        raise MergeError("every part was cut before its header was written: nothing to merge")
    paths = [h.path for h in headers]
    records, per_part = _merged_metadata(headers, extra_metadata or {})
    attachments = _merged_attachments(headers)
    mission = _mission(paths[0])
    scene = FleetScene(mission.exogenous.name, build_hierarchy(mission))
    readers = [_PartReader(i, p) for i, p in enumerate(paths)]
    tally = _Tally()

    stream: Iterable[_Message] = heapq.merge(*(r.messages() for r in readers), key=_log_time)
    stream = _owned_topics_checked(stream, paths)
    stream = _without_part_summaries(stream, tally)
    stream = _fleet_events_once(stream, tally)
    stream = _with_fleet_scene(stream, scene, readers, tally)

    partial = out.with_name(out.name + ".partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with partial.open("wb") as file:
            sink = _McapOut(file, paths)
            sink.header(records, attachments)
            for message in stream:
                sink.write(message)
            if summary is not None:
                closing = outcome_messages(0.0, summary, list(failures)) if failures is not None else [
                    (SUMMARY_TOPIC, "gcs.FlightSummary", None, 0.0, plain(summary))
                ]  # fmt: skip
                for topic, schema_name, _, _, obj in closing:
                    sink.write(_made(topic, schema_name, sink.last_log_time, obj))
            sink.finish()
        os.replace(partial, out)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            partial.unlink()
        raise
    read = {r.path: r.report(tally.summaries.get(r.index)) for r in readers}
    reports = tuple(read[p] if p in read else _unwritten_part(p, unwritten[p]) for p in given)
    report = MergeReport(out, reports, dict(sink.counts), dict(tally.dropped), per_part)
    for part in report.truncated:
        log.warning("merge: %s is cut off (%s); merged its %d messages up to the cut", part.path,
                    part.truncated, part.messages)  # fmt: skip
    log.info("merge: %d parts, %d messages into %s", len(paths), sum(report.topics.values()), out)
    return report


def _unwritten_part(path: Path, cut: str | None) -> PartReport:
    return PartReport(path, 0, None, f"cut before its header was written ({cut})", 0, None)


# --- metadata and attachments -------------------------------------------------------------------
@dataclass(frozen=True)
class _PartHeader:
    """What a recording holds before its first chunk: metadata records and attachments."""

    path: Path
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, Attachment]
    cut: str | None  # the file ended (or broke) before its first chunk: why

    @property
    def unwritten(self) -> bool:
        """Cut before its header was written (the process died as it started): nothing to merge."""
        return self.cut is not None and MISSION_ATTACHMENT not in self.attachments


def _read_header(path: Path) -> _PartHeader:
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, Attachment] = {}
    cut = None
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    attachments[record.name] = record
                elif isinstance(record, Chunk):
                    break
        except _CUT as exc:
            cut = str(exc) or type(exc).__name__
    return _PartHeader(path, metadata, attachments, cut)


def _merged_metadata(
    headers: Sequence[_PartHeader], extra: dict[str, str]
) -> tuple[dict[str, dict[str, str]], tuple[str, ...]]:
    """The merged file's metadata records ("flight", "merge", then the parts' others) and the
    "flight" fields that differ between parts. A part at odds on `FLIGHT_FIELDS` raises MergeError."""
    flights = [h.metadata.get(FLIGHT_RECORD, {}) for h in headers]
    first = headers[0]
    for header, flight in zip(headers[1:], flights[1:], strict=True):
        for key in FLIGHT_FIELDS:
            if flight.get(key) != flights[0].get(key):
                raise MergeError(
                    f"{header.path}: flight metadata '{key}' is {_shown(flight.get(key))}, but in "
                    f"{first.path} it is {_shown(flights[0].get(key))}: not the same flight"
                )
    merged: dict[str, str] = {}
    merge: dict[str, str] = {"parts": str(len(headers))}
    merge |= {f"part{i}.file": h.path.name for i, h in enumerate(headers)}
    per_part: list[str] = []
    for key in dict.fromkeys(k for flight in flights for k in flight):
        values = [flight.get(key) for flight in flights]
        if all(v == values[0] for v in values):
            merged[key] = values[0]  # type: ignore[assignment]  # every part has it: not None
        else:
            merge |= {f"part{i}.{key}": v for i, v in enumerate(values) if v is not None}
            per_part.append(key)
    for key, value in extra.items():
        if key in FLIGHT_FIELDS and merged.get(key, value) != value:
            log.info("merge: flight metadata '%s': %r in the parts, %r given", key, merged[key], value)
        merged[key] = value
    others = _agreed_or_per_part(headers, lambda h: h.metadata, skip={FLIGHT_RECORD, MERGE_RECORD})
    merges = {f"part{i}/{MERGE_RECORD}": h.metadata[MERGE_RECORD] for i, h in enumerate(headers)
              if MERGE_RECORD in h.metadata}  # fmt: skip
    return {FLIGHT_RECORD: merged, MERGE_RECORD: merge, **others, **merges}, tuple(per_part)


def _merged_attachments(headers: Sequence[_PartHeader]) -> dict[str, Attachment]:
    """mission.toml (which every part must have, identical), then the parts' other attachments."""
    first = headers[0]
    reference = first.attachments.get(MISSION_ATTACHMENT)
    for header in headers:
        mine = header.attachments.get(MISSION_ATTACHMENT)
        if mine is None:
            raise MergeError(f"{header.path}: no {MISSION_ATTACHMENT} attachment (not a flight recording?)")
        if reference is not None and mine.data != reference.data:
            raise MergeError(
                f"{header.path}: its {MISSION_ATTACHMENT} differs from {first.path}'s: not the same mission"
            )
    assert reference is not None
    others = _agreed_or_per_part(headers, lambda h: h.attachments, skip={MISSION_ATTACHMENT})
    return {MISSION_ATTACHMENT: reference} | {name: replace(a, name=name) for name, a in others.items()}


def _agreed_or_per_part(
    headers: Sequence[_PartHeader], items: Callable[[_PartHeader], dict[str, Any]], skip: set[str]
) -> dict[str, Any]:
    """Named items kept once if every part that has one agrees, else once per part as part<i>/<name>."""
    out: dict[str, Any] = {}
    names = dict.fromkeys(n for h in headers for n in items(h) if n not in skip)
    for name in names:
        held = [(i, items(h)[name]) for i, h in enumerate(headers) if name in items(h)]
        if all(_same(item, held[0][1]) for _, item in held):
            out[name] = held[0][1]
        else:
            out |= {f"part{i}/{name}": item for i, item in held}
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, Attachment):  # the times it was added may differ; the content may not
        return (a.media_type, a.data) == (b.media_type, b.data)
    return bool(a == b)


def _shown(value: str | None) -> str:
    return "absent" if value is None else repr(value)


def _mission(path: Path) -> Mission:
    """The flight's mission, read as replay reads it (the parts' mission.toml agree)."""
    try:
        return open_recording(path).mission
    except ReplayError as exc:
        raise MergeError(str(exc)) from exc


def _check_paths(parts: Sequence[Path], out: Path) -> None:
    if not parts:
        raise MergeError("no recordings to merge")
    for p in parts:
        if not p.is_file():
            raise MergeError(f"{p}: no such file")
    if out.exists() and any(out.samefile(p) for p in parts):
        raise MergeError(f"{out}: the merged file would overwrite one of its parts")
    if len({p.resolve() for p in parts}) != len(parts):
        raise MergeError("the same file is given twice as a part")


# --- reading the parts --------------------------------------------------------------------------
@dataclass(frozen=True)
class _SchemaInfo:
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class _ChannelInfo:
    topic: str
    encoding: str
    metadata: tuple[tuple[str, str], ...]
    schema: _SchemaInfo | None


@dataclass(frozen=True, slots=True)
class _Message:
    part: int  # -1: made by the merge
    channel: _ChannelInfo
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


def _log_time(m: _Message) -> int:
    return m.log_time


class _PartReader:
    """One part's messages in log-time order, and how far it could be read."""

    def __init__(self, index: int, path: Path) -> None:
        self.index, self.path = index, path
        self.count = 0
        self.reordered = 0
        self.late = 0  # out of order by more than the window: written out of order
        self.last_log_time: int | None = None
        self.truncated: str | None = None
        self.ended = False

    def reaches(self, log_time: int) -> bool:
        """The part has messages at or after `log_time` (known once the merge passed it)."""
        return not self.ended or (self.last_log_time is not None and self.last_log_time >= log_time)

    def messages(self) -> Iterator[_Message]:
        # A small heap puts back what a real-time loop recorded late; (time, n) keeps ties in file order.
        window: list[tuple[int, int, _Message]] = []
        latest = -1
        for n, m in enumerate(self._in_file_order()):
            if m.log_time < latest:
                self.reordered += 1
            latest = max(latest, m.log_time)
            heapq.heappush(window, (m.log_time, n, m))
            if len(window) > REORDER_WINDOW:
                yield self._passed(heapq.heappop(window)[2])
        while window:
            yield self._passed(heapq.heappop(window)[2])
        self.ended = True
        if self.late:
            log.warning("merge: %s has %d messages out of log-time order by more than %d messages;"
                        " they stay out of order", self.path, self.late, REORDER_WINDOW)  # fmt: skip

    def _passed(self, m: _Message) -> _Message:
        self.late += self.last_log_time is not None and m.log_time < self.last_log_time
        self.last_log_time = m.log_time if self.last_log_time is None else max(self.last_log_time, m.log_time)
        return m

    def _in_file_order(self) -> Iterator[_Message]:
        schemas_by_id: dict[int, _SchemaInfo] = {}
        channels: dict[int, _ChannelInfo] = {}
        with self.path.open("rb") as f:
            try:
                for record in StreamReader(f).records:
                    if isinstance(record, Message):
                        channel = channels[record.channel_id]
                        self.count += 1
                        yield _Message(self.index, channel, record.log_time, record.publish_time,
                                       record.sequence, record.data)  # fmt: skip
                    elif isinstance(record, Schema):
                        schemas_by_id[record.id] = _SchemaInfo(record.name, record.encoding, record.data)
                    elif isinstance(record, Channel):
                        channels[record.id] = _ChannelInfo(
                            record.topic, record.message_encoding, tuple(sorted(record.metadata.items())),
                            schemas_by_id.get(record.schema_id),
                        )  # fmt: skip
            except _CUT as exc:
                self.truncated = str(exc) or type(exc).__name__

    def report(self, summary: dict[str, Any] | None) -> PartReport:
        last = None if self.last_log_time is None else self.last_log_time / 1e9
        return PartReport(self.path, self.count, last, self.truncated, self.reordered, summary)


# --- the stages between the parts and the merged file ------------------------------------------
@dataclass
class _Tally:
    dropped: Counter[str] = field(default_factory=Counter)
    summaries: dict[int, dict[str, Any]] = field(default_factory=dict)


def _owned_topics_checked(messages: Iterable[_Message], parts: Sequence[Path]) -> Iterator[_Message]:
    """Each per-aircraft topic is recorded by one part only (two would be two agents for one aircraft)."""
    owner: dict[str, int] = {}
    for m in messages:
        topic = m.channel.topic
        if topic not in FLEET_TOPICS and owner.setdefault(topic, m.part) != m.part:
            raise MergeError(
                f"{topic} is recorded in both {parts[owner[topic]]} and {parts[m.part]}: two agents for"
                " one aircraft (or a fleet-wide channel this merge does not know)"
            )
        yield m


def _without_part_summaries(messages: Iterable[_Message], tally: _Tally) -> Iterator[_Message]:
    for m in messages:
        if m.channel.topic == SUMMARY_TOPIC:
            tally.dropped[SUMMARY_TOPIC] += 1
            tally.summaries[m.part] = json.loads(m.data)
        else:
            yield m


def _fleet_events_once(messages: Iterable[_Message], tally: _Tally) -> Iterator[_Message]:
    """A fleet-wide event (no vehicle) every agent recorded alike (the mission's start, its
    landing) is kept once: the first part's."""
    seen: set[tuple[int, bytes]] = set()
    for m in messages:
        if m.channel.topic == events.TOPIC and b'"vehicle":null' in m.data:
            key = (m.log_time, m.data)
            if key in seen:
                tally.dropped[events.TOPIC] += 1
                continue
            seen.add(key)
        yield m


@dataclass(frozen=True)
class _Latest:
    """An aircraft's latest telemetry, decoded only if a scene draws it (most are not)."""

    part: int
    seen: int  # order of first appearance
    telemetry: bytes


def _is_scene_topic(topic: str) -> bool:
    return topic in (TF_TOPIC, FORMATION_TOPIC) or (topic.startswith("/vehicle/") and topic.endswith("/pose"))


def _with_fleet_scene(
    messages: Iterable[_Message], scene: FleetScene, readers: Sequence[_PartReader], tally: _Tally
) -> Iterator[_Message]:
    """The parts' scenes replaced by the fleet's, drawn from the merged telemetry."""
    due: int | None = None  # a scene to draw once every message up to this log time has passed
    latest: dict[str, _Latest] = {}
    for m in messages:
        if due is not None and m.log_time > due:
            yield from _fleet_scene(scene, due, latest, readers)
            due = None
        topic = m.channel.topic
        if _is_scene_topic(topic):
            tally.dropped[topic] += 1
            if topic == FORMATION_TOPIC:  # one per part's scene: the instant it drew
                due = m.log_time
            continue
        if topic.startswith("/vehicle/") and topic.endswith("/telemetry"):
            name = topic.split("/")[2]
            seen = latest[name].seen if name in latest else len(latest)
            latest[name] = _Latest(m.part, seen, m.data)
        yield m
    if due is not None:
        yield from _fleet_scene(scene, due, latest, readers)


def _fleet_scene(
    scene: FleetScene, log_time: int, latest: dict[str, _Latest], readers: Sequence[_PartReader]
) -> Iterator[_Message]:
    drawn = {}
    for name, last in sorted(latest.items(), key=lambda item: (item[1].part, item[1].seen)):
        if readers[last.part].reaches(log_time):  # else its part ended before: not drawn frozen
            tel = json.loads(last.telemetry)
            if tel.get("pos_ned_m") is not None and tel.get("q_wxyz") is not None:
                drawn[name] = (tel["pos_ned_m"], tel["q_wxyz"])
    # log_time / 1e9 gives back log_time when FleetScene stamps it (exact below 2**51 ns, 26 days).
    for topic, schema_name, _, _, obj in scene.messages(log_time / 1e9, drawn):
        yield _made(topic, schema_name, log_time, obj)


# --- writing ------------------------------------------------------------------------------------
def _json(obj: Any) -> bytes:
    return json.dumps(obj, separators=(",", ":")).encode()  # as the recorder's writer encodes


def _made(topic: str, schema_name: str, log_time: int, obj: Any) -> _Message:
    """A message of the merge's own (the scene, the summary), encoded as the recorder encodes it."""
    return _Message(-1, _made_channel(topic, schema_name), log_time, log_time, 0, _json(obj))


@functools.cache
def _made_channel(topic: str, schema_name: str) -> _ChannelInfo:
    schema = json.dumps(schemas.SCHEMAS[schema_name]).encode()  # the writer's bytes for it
    return _ChannelInfo(topic, "json", (), _SchemaInfo(schema_name, "jsonschema", schema))


class _McapOut:
    """The merged file: a channel per topic, with its schema, registered on first use."""

    def __init__(self, file: BinaryIO, parts: Sequence[Path]) -> None:
        self._writer = Writer(file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="formation-gcs")
        self._parts = parts
        self._schema_ids: dict[_SchemaInfo, int] = {}
        self._channel_ids: dict[_ChannelInfo, int] = {}
        self._topics: dict[str, int] = {}  # the part that registered each topic, for errors
        self.counts: Counter[str] = Counter()
        self.last_log_time = 0

    def header(self, metadata: dict[str, dict[str, str]], attachments: dict[str, Attachment]) -> None:
        for name, values in metadata.items():
            self._writer.add_metadata(name, values)
        for name, a in attachments.items():
            self._writer.add_attachment(a.create_time, a.log_time, name, a.media_type, a.data)

    def write(self, m: _Message) -> None:
        channel_id = self._channel_ids.get(m.channel)
        if channel_id is None:
            channel_id = self._register(m)
        self._writer.add_message(channel_id, log_time=m.log_time, data=m.data, publish_time=m.publish_time,
                                 sequence=m.sequence)  # fmt: skip
        self.counts[m.channel.topic] += 1
        self.last_log_time = max(self.last_log_time, m.log_time)

    def finish(self) -> None:
        self._writer.finish()

    def _register(self, m: _Message) -> int:
        info = m.channel
        if info.topic in self._topics:
            part = self._topics[info.topic]
            raise MergeError(
                f"{info.topic}: {self._part(m.part)} and {self._part(part)} record it with different"
                " schemas, encodings or channel metadata"
            )
        schema_id = 0
        if info.schema is not None:
            schema_id = self._schema_ids.get(info.schema, 0)
            if not schema_id:
                s = info.schema
                schema_id = self._schema_ids[s] = self._writer.register_schema(s.name, s.encoding, s.data)
        channel_id = self._writer.register_channel(info.topic, info.encoding, schema_id, dict(info.metadata))
        self._channel_ids[info] = channel_id
        self._topics[info.topic] = m.part
        return channel_id

    def _part(self, index: int) -> str:
        return "the merge's own messages" if index < 0 else str(self._parts[index])
