"""Read a flight recording, tolerating a file cut off mid-write."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader


class RecordingTruncated(Exception):
    """The file ends early; `messages_read` messages before the cut were readable."""

    def __init__(self, path: Path, messages_read: int, reason: str) -> None:
        super().__init__(
            f"{path}: recording is truncated or corrupt after {messages_read} messages ({reason})"
        )
        self.messages_read = messages_read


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
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    count += 1
                    yield RecordedMessage(ch.topic, ch.message_encoding, record.log_time, record.data)
        except (McapError, EOFError, ValueError, KeyError, struct.error) as exc:
            if strict:
                raise RecordingTruncated(path, count, str(exc) or type(exc).__name__) from exc


def read_metadata(path: Path) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    with path.open("rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Metadata):
                    out[record.name] = dict(record.metadata)
        except (McapError, EOFError, ValueError, struct.error):
            pass
    return out
