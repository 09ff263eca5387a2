"""Read a flight recording, tolerating a file cut off mid-write."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Message, Metadata
from mcap.stream_reader import StreamReader


class RecordingTruncated(Exception):
    """The file ends early; `messages_read` messages before the cut were readable."""

    def __init__(self, path: Path, messages_read: int, reason: str, last_time_s: float | None = None) -> None:
        upto = "" if last_time_s is None else f", the last at t = {last_time_s:.2f} s"
        super().__init__(
            f"{path}: recording is truncated or corrupt after {messages_read} messages{upto} ({reason})"
        )
        self.messages_read = messages_read
        self.last_time_s = last_time_s


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    encoding: str
    log_time_ns: int
    data: bytes


def read_messages(path: Path, strict: bool = False) -> Iterator[RecordedMessage]:
    """Every message in file order; on a cut-off file, stop at the cut (or raise if strict)."""
    channels: dict[int, Channel] = {}
    count = 0
    last_ns: int | None = None
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    count += 1
                    last_ns = record.log_time
                    yield RecordedMessage(ch.topic, ch.message_encoding, record.log_time, record.data)
        except (McapError, EOFError, ValueError, KeyError, struct.error) as exc:
            if strict:
                last_s = None if last_ns is None else last_ns / 1e9
                raise RecordingTruncated(path, count, str(exc) or type(exc).__name__, last_s) from exc


def read_topic(path: Path, topic: str) -> Iterator[RecordedMessage]:
    """One channel's messages in file order, through the file's index where it has one (a
    sparse channel such as /events then costs the chunks that hold it, not the whole file); a
    file without its summary (cut off) is read whole, to the cut."""
    with path.open("rb") as f:
        try:
            reader = make_reader(f)
            indexed = reader.get_summary() is not None
        except (McapError, EOFError, ValueError, KeyError, struct.error):
            indexed = False
        if indexed:
            for _, channel, message in reader.iter_messages(topics=[topic], log_time_order=False):
                yield RecordedMessage(channel.topic, channel.message_encoding, message.log_time, message.data)
            return
    yield from (m for m in read_messages(path) if m.topic == topic)


def read_metadata(path: Path) -> dict[str, dict[str, str]]:
    return {r.name: dict(r.metadata) for r in _header_records(path) if isinstance(r, Metadata)}


def read_attachments(path: Path) -> dict[str, bytes]:
    return {r.name: r.data for r in _header_records(path) if isinstance(r, Attachment)}


def _header_records(path: Path) -> list[Metadata | Attachment]:
    """Metadata and attachments: FlightRecorder writes them before the first chunk."""
    out: list[Metadata | Attachment] = []
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Metadata | Attachment):
                    out.append(record)
                elif isinstance(record, Chunk):
                    break
        except (McapError, EOFError, ValueError, struct.error):
            pass
    return out
