"""The recorder's writer process: JSON building, MCAP writing and zstd, away from the flight.

`FlightRecorder` (gcs/record/recorder.py) starts it as `python -P -m gcs.record.writer FD` with
the MCAP file open on FD, and feeds its stdin with frames: an 8-byte length, then a pickled
list of items (the first frame: metadata and attachments). A zero-length frame is a clean
close. The process lives exactly as long as that pipe: end of input without the closing frame
means the flight process died (SIGKILL, a crash), and the file is finished all the same, with
everything that arrived. It runs in its own session, so a terminal's Ctrl-C or hang-up
does not reach it, and ignores SIGINT and SIGTERM (a service manager may signal all of a
service's processes): the flight, which first lands the fleet, decides when recording ends.

The outcome (messages per topic, errors, CPU time) goes back to the parent pickled on stdout.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import pickle
import signal
import sys
import time
from typing import Any, BinaryIO

from mcap.writer import CompressionType, Writer

log = logging.getLogger("gcs.record.writer")

MAVLINK_ENCODING = "mavlink2"  # raw frames exactly as on the wire
CHUNK_BYTES = 64 * 1024  # what a SIGKILL of this process loses at most (plus the pipe's backlog)
# Item kinds, the first element of each item tuple.
RAW = 0  # (RAW, vehicle, "rx" | "tx", time_s, frame bytes)
JSON = 1  # (JSON, topic, schema name, JSON schema, time_s, JSON-ready object)
BUILD = 2  # (BUILD, build, args): build(*args) returns (topic, schema name, schema, time_s, obj)s
POLL_S = 0.01  # how often the writer looks for input (see FrameReader)
_ERRORS_KEPT = 20  # messages of the first errors, for the parent to show


class McapSink:
    """One MCAP file: channels and schemas registered on first use, messages counted per topic."""

    def __init__(self, file: BinaryIO, metadata: dict[str, str], attachments: dict[str, str]) -> None:
        self._writer = Writer(file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="formation-gcs")
        self._writer.add_metadata("flight", metadata)
        for name, text in attachments.items():
            self._writer.add_attachment(0, 0, name, "text/plain", text.encode("utf-8"))
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.errors: list[str] = []
        self.error_count = 0

    def add(self, item: tuple[Any, ...]) -> None:
        """Write one item. A bad item (its builder fails, its object is not JSON) is logged and
        skipped; an error of the file itself (disk full) propagates: the file cannot go on."""
        try:
            messages = self._encode(item)
        except Exception as exc:
            what = item[1] if item[0] != BUILD else getattr(item[1], "__qualname__", repr(item[1]))
            self.error(str(what), exc)
            return
        for channel, topic, stamp_ns, data in messages:
            self._writer.add_message(channel, log_time=stamp_ns, data=data, publish_time=stamp_ns)
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def finish(self) -> None:
        self._writer.finish()

    def _encode(self, item: tuple[Any, ...]) -> list[tuple[int, str, int, bytes]]:
        kind = item[0]
        if kind == RAW:
            _, vehicle, direction, time_s, frame = item
            topic = f"/mavlink/{vehicle}/{direction}"
            channel = self._channel(topic, MAVLINK_ENCODING, 0, {"dialect": "common", "mavlink": "2"})
            return [(channel, topic, _ns(time_s), frame)]
        if kind == JSON:
            return [self._json(*item[1:])]
        _, build, args = item
        return [self._json(*message) for message in build(*args)]

    def _json(self, topic: str, schema_name: str, schema: dict[str, Any], time_s: float, obj: Any):  # type: ignore[no-untyped-def]
        schema_id = self._schemas.get(schema_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(schema_name, "jsonschema", json.dumps(schema).encode())
            self._schemas[schema_name] = schema_id
        channel = self._channel(topic, "json", schema_id, {})
        return channel, topic, _ns(time_s), json.dumps(obj, separators=(",", ":")).encode()

    def _channel(self, topic: str, encoding: str, schema_id: int, meta: dict[str, str]) -> int:
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(topic, encoding, schema_id, meta)
        return self._channels[topic]

    def error(self, what: str, exc: Exception) -> None:
        self.error_count += 1
        if self.error_count <= _ERRORS_KEPT:
            self.errors.append(f"{what}: {type(exc).__name__}: {exc}")
            log.error("could not record %s", what, exc_info=exc)


def _ns(time_s: float) -> int:
    return max(0, round(time_s * 1e9))


class FrameReader:
    """Frames from a pipe, read without blocking and polled every `POLL_S`.

    Why not a blocking read: a reader blocked on a pipe is woken by each write as a "sync"
    wake-up, which the kernel serves by running the reader on the writer's core (it expects the
    writer to wait). The writer here is the control loop, which does not wait, so each batch
    cost it about a millisecond on a busy machine. A reader that wakes on its own timer goes to
    whichever core is free.
    """

    def __init__(self, fd: int) -> None:
        os.set_blocking(fd, False)
        self._fd = fd
        self._buffer = bytearray()
        self._ended = False

    def next(self) -> bytes | None:
        """The next frame's payload; None at the end of input, b"" for the closing frame."""
        while True:
            if len(self._buffer) >= 8:
                end = 8 + int.from_bytes(self._buffer[:8], "little")
                if len(self._buffer) >= end:
                    data = bytes(self._buffer[8:end])
                    del self._buffer[:end]
                    return data
            if self._ended:
                return None  # a frame cut short, if anything: the parent died mid-write
            try:
                chunk = os.read(self._fd, 1 << 16)
            except BlockingIOError:
                time.sleep(POLL_S)
                continue
            self._ended = not chunk
            self._buffer += chunk


def main(argv: list[str]) -> int:
    """argv: the file's descriptor and its path (for messages)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _lowest_priority()
    logging.basicConfig(level=logging.INFO, format="recorder (writer process) %(levelname)s: %(message)s")
    results = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # stdout carries the outcome only; a stray print goes to stderr
    outcome: dict[str, Any] = {
        "fatal": None,
        "counts": {},
        "errors": [],
        "error_count": 0,
    }
    try:
        with os.fdopen(int(argv[0]), "wb") as file:
            _record(FrameReader(sys.stdin.fileno()), file, argv[1], outcome)
    except Exception as exc:  # the file itself failed (disk full, ...): nothing more can be written
        outcome["fatal"] = f"{type(exc).__name__}: {exc}"
        log.exception("writing %s failed", argv[1])
    outcome["cpu_s"] = time.process_time()
    with contextlib.suppress(BrokenPipeError):  # nobody to tell if the flight process is gone
        results.write(pickle.dumps(outcome))
        results.close()
    return 1 if outcome["fatal"] else 0


def _lowest_priority() -> None:
    """Run only on CPU time the flight does not want (Linux SCHED_IDLE, else nice 19).

    On a busy machine the recording then falls behind, and catches up once the flight is
    over, instead of the control loop giving way: on a shared two-core machine a writer at
    normal priority took 12-18 % of the loop's speed, at nice 19 6-10 %, SCHED_IDLE 0-5 %.
    """
    os.nice(19)
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))


def _record(frames: FrameReader, file: BinaryIO, path: str, outcome: dict[str, Any]) -> None:
    header = frames.next()
    metadata, attachments = pickle.loads(header) if header else ({}, {})
    sink = McapSink(file, metadata, attachments)
    # The outcome reads the sink's live counters, so they are there even if the file fails.
    outcome.update(counts=sink.counts, errors=sink.errors)
    try:
        while (frame := frames.next()) != b"":
            if frame is None:
                log.warning("the flight process is gone; finishing %s with what arrived", path)
                break
            try:
                batch = pickle.loads(frame)
            except Exception as exc:  # e.g. a builder this process cannot import
                sink.error(f"a batch of {len(frame)} bytes (its messages are lost)", exc)
                continue
            for item in batch:
                sink.add(item)
        sink.finish()
    finally:
        outcome["error_count"] = sink.error_count


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
