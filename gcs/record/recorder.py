"""An MCAP writer on its own thread, so recording never stalls the control loop.

The loop only puts tuples on a queue. Chunks are small (64 KiB) so a flight killed with SIGKILL
loses at most the last chunk; `close()` (also on SIGINT/SIGTERM via the flight's `finally`)
writes the summary section so the file is complete and indexed.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Literal

from mcap.writer import CompressionType, Writer

log = logging.getLogger(__name__)

MAVLINK_ENCODING = "mavlink2"  # raw frames exactly as on the wire
_STOP = object()

# A decoded message for the writer: (topic, schema name, JSON schema, time_s, JSON-ready object).
JsonMessage = tuple[str, str, dict[str, Any], float, Any]


class FlightRecorder:
    def __init__(self, path: Path, metadata: dict[str, str], attachments: dict[str, str]) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        # A finished chunk (larger than the file buffer) reaches the OS as it is written, so a
        # SIGKILL loses only the chunk still being filled.
        self._file = path.open("wb")
        self._writer = Writer(self._file, chunk_size=64 * 1024, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="formation-gcs")
        self._writer.add_metadata("flight", metadata)
        for name, text in attachments.items():
            self._writer.add_attachment(0, 0, name, "text/plain", text.encode("utf-8"))
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._counts: dict[str, int] = {}
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="mcap-recorder", daemon=True)
        self._thread.start()

    # --- called from the control loop: never blocks ----------------------------------------
    def raw(self, vehicle: str, direction: Literal["rx", "tx"], time_s: float, frame: bytes) -> None:
        self._queue.put(("raw", f"/mavlink/{vehicle}/{direction}", time_s, frame))

    def json(self, topic: str, schema_name: str, schema: dict[str, Any], time_s: float, obj: Any) -> None:
        self._queue.put(("json", topic, time_s, (schema_name, schema, obj)))

    def submit(self, build: Callable[..., Iterable[JsonMessage]], *args: Any) -> None:
        """Run `build(*args)` on the writer thread and write the JSON messages it returns.

        The loop hands over its (immutable) values as they are; turning them into JSON costs
        the loop nothing.
        """
        self._queue.put(("build", "", 0.0, (build, args)))

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic (settled after close())."""
        return dict(self._counts)

    def close(self) -> None:
        self._queue.put(_STOP)
        self._thread.join(timeout=30)
        self._writer.finish()
        self._file.close()

    # --- writer thread ---------------------------------------------------------------------
    def _run(self) -> None:
        while (item := self._queue.get()) is not _STOP:
            try:
                self._write(*item)
            except Exception:  # a bad record must not end the recording
                log.exception("recorder: could not write a message")

    def _write(self, kind: str, topic: str, time_s: float, payload: Any) -> None:
        if kind == "build":
            build, args = payload
            for topic_, schema_name, schema, t_s, obj in build(*args):
                self._write("json", topic_, t_s, (schema_name, schema, obj))
            return
        stamp_ns = max(0, round(time_s * 1e9))
        if kind == "raw":
            channel = self._channel(topic, MAVLINK_ENCODING, 0, {"dialect": "common", "mavlink": "2"})
            data = payload
        else:
            schema_name, schema, obj = payload
            schema_id = self._schemas.get(schema_name)
            if schema_id is None:
                schema_id = self._writer.register_schema(
                    schema_name, "jsonschema", json.dumps(schema).encode()
                )
                self._schemas[schema_name] = schema_id
            channel = self._channel(topic, "json", schema_id, {})
            data = json.dumps(obj, separators=(",", ":")).encode()
        self._writer.add_message(channel, log_time=stamp_ns, data=data, publish_time=stamp_ns)
        self._counts[topic] = self._counts.get(topic, 0) + 1

    def _channel(self, topic: str, encoding: str, schema_id: int, meta: dict[str, str]) -> int:
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(topic, encoding, schema_id, meta)
        return self._channels[topic]
