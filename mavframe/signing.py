"""MAVLink 2 message signing (https://mavlink.io/en/guide/message_signing.html), pure.

A signed frame has incompat flag 0x01 set (so its CRC is over the flagged header) and 13 more
bytes: the link id, a 48-bit timestamp in 10 µs units since 2015-01-01 UTC, and the first 6
bytes of SHA-256(secret key + the frame up to its CRC + link id + timestamp).

Acceptance, per the spec: each stream (link id, sysid, compid) must carry strictly increasing
timestamps (else: replayed); a stream not seen before is accepted only if its timestamp is at
most one minute behind ours (else: too old). Unlike pymavlink, a stream's timestamp moves only
once the signature checks out, so a forged frame with a far-future timestamp cannot lock a
real sender out. Our own timestamp never runs backwards: the larger of our clock and the newest
accepted timestamp, plus one per frame sent. The time source is injected.
"""

from __future__ import annotations

import enum
import hashlib
import logging
import os
import secrets
import stat
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import common as dialect

from mavframe import CHECKSUM_LEN, HEADER_LEN, MAGIC, SIGNATURE_LEN, SIGNED, crc, split, unpack

KEY_LEN = 32
EPOCH_2015_UNIX_S = 1_420_070_400
TICKS_PER_S = 100_000  # the timestamp's unit is 10 µs
NEW_STREAM_WINDOW = 60 * TICKS_PER_S  # the spec's "one minute"
# Radios inject RADIO_STATUS unsigned into the link: the spec's example of a message a system
# may accept unsigned.
UNSIGNED_ALLOWED = frozenset({dialect.MAVLINK_MSG_ID_RADIO_STATUS})


class SigningKeyError(ValueError):
    """A key file that is not one line of 64 hex characters, or that others may read."""


def load_key(path: Path) -> bytes:
    """The 32-byte secret of a key file: 64 hex characters on one line, readable by its owner only."""
    try:
        mode = path.stat().st_mode
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(f"{path}: cannot read the signing key ({exc})") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(
            f"{path}: others may read this signing key (mode {stat.S_IMODE(mode):04o}): chmod 600 {path}"
        )
    lines = text.splitlines()
    hex_key = lines[0].strip() if len(lines) == 1 else ""
    if len(hex_key) != 2 * KEY_LEN or any(c not in "0123456789abcdefABCDEF" for c in hex_key):
        raise SigningKeyError(f"{path}: a signing key is 64 hex characters (32 bytes) on one line")
    return bytes.fromhex(hex_key)


def write_new_key(path: Path) -> bytes:
    """A new random key written as `load_key` reads it, created mode 600 (FileExistsError if
    the file exists: a key vehicles hold is not replaced by accident)."""
    key = secrets.token_bytes(KEY_LEN)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as out:
        out.write(key.hex() + "\n")
    return key


def timestamp_of(unix_s: float) -> int:
    """The signing timestamp (10 µs units since 2015-01-01 UTC) of a Unix time."""
    return max(int((unix_s - EPOCH_2015_UNIX_S) * TICKS_PER_S), 0)


def signature(key: bytes, signed_part: bytes) -> bytes:
    """The 6-byte signature of a frame's bytes from its magic to its timestamp, inclusive."""
    return hashlib.sha256(key + signed_part).digest()[:6]


def sign(frame: bytes, key: bytes, link_id: int, timestamp: int) -> bytes:
    """An unsigned MAVLink 2 frame signed: the flag set, its CRC redone, the 13 bytes appended."""
    if len(frame) < HEADER_LEN + CHECKSUM_LEN or frame[0] != MAGIC or frame[2] & SIGNED:
        raise ValueError("only an unsigned MAVLink 2 frame can be signed")
    msg_id = frame[7] | frame[8] << 8 | frame[9] << 16
    body = bytes((frame[1], frame[2] | SIGNED)) + frame[3:-CHECKSUM_LEN]
    head = b"\xfd" + body + crc(body, dialect.mavlink_map[msg_id].crc_extra).to_bytes(2, "little")
    part = head + bytes((link_id & 0xFF,)) + (timestamp & 0xFFFF_FFFF_FFFF).to_bytes(6, "little")
    return part + signature(key, part)


class Verdict(enum.Enum):
    ACCEPTED = "accepted"  # signed with our key, fresh
    UNSIGNED_ALLOWED = "unsigned, allowed"  # e.g. a radio's RADIO_STATUS
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAYED = "replayed"  # not newer than its stream's last accepted frame
    TOO_OLD = "too old"  # a new stream more than a minute behind our clock

    @property
    def accepted(self) -> bool:
        return self in (Verdict.ACCEPTED, Verdict.UNSIGNED_ALLOWED)


class Signing:
    """One link's signing: signs what it sends, judges what it receives (per the module doc)."""

    def __init__(
        self, key: bytes, link_id: int, now_unix_s: Callable[[], float],
        unsigned_allowed: frozenset[int] = UNSIGNED_ALLOWED,
    ) -> None:  # fmt: skip
        if len(key) != KEY_LEN:
            raise SigningKeyError(f"a signing key is {KEY_LEN} bytes, not {len(key)}")
        self._key = key
        self.link_id = link_id
        self._now = now_unix_s
        self._unsigned_allowed = unsigned_allowed
        self._timestamp = 0  # the last one sent or accepted
        self._streams: dict[tuple[int, int, int], int] = {}

    def timestamp(self) -> int:
        """Ours now: never behind the clock, never behind anything sent or accepted."""
        return max(self._timestamp, timestamp_of(self._now()))

    def sign(self, frame: bytes) -> bytes:
        self._timestamp = max(self._timestamp + 1, timestamp_of(self._now()))
        return sign(frame, self._key, self.link_id, self._timestamp)

    def judge(self, frame: bytes) -> Verdict:
        """One whole frame's verdict; a signed one accepted moves its stream's timestamp."""
        if frame[0] != MAGIC or not frame[2] & SIGNED:  # allowed: only whole, CRC-good frames
            allowed = frame[0] == MAGIC and unpack(frame, self._unsigned_allowed) is not None
            return Verdict.UNSIGNED_ALLOWED if allowed else Verdict.UNSIGNED
        part, sig = frame[:-6], frame[-6:]
        link_id = frame[-SIGNATURE_LEN]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, frame[5], frame[6])
        last = self._streams.get(stream)
        if last is not None and stamp <= last:
            return Verdict.REPLAYED
        if last is None and stamp + NEW_STREAM_WINDOW < self.timestamp():
            return Verdict.TOO_OLD
        if signature(self._key, part) != sig:
            return Verdict.BAD_SIGNATURE
        self._streams[stream] = stamp
        self._timestamp = max(self._timestamp, stamp)
        return Verdict.ACCEPTED


class SigningGate:
    """A link's datagrams through its `Signing`: frames out signed, frames in judged, and only
    accepted ones handed on. Rejections are counted per verdict and logged once per kind (a
    flood of forged frames is one line, not one per frame)."""

    def __init__(self, signing: Signing, name: str, log: logging.Logger) -> None:
        self.signing = signing
        self.name = name
        self._log = log
        self.counts: dict[Verdict, int] = dict.fromkeys(Verdict, 0)

    def outbound(self, frame: bytes) -> bytes:
        return self.signing.sign(frame)

    def inbound(self, datagram: bytes) -> bytes | None:
        """The datagram's accepted frames (None: none); a datagram that is not whole MAVLink 2
        frames carries no signature anyone could check, so it counts as unsigned."""
        frames = split(datagram)
        if frames is None:
            self._count(Verdict.UNSIGNED)
            return None
        kept = []
        for frame in frames:
            verdict = self.signing.judge(frame)
            self._count(verdict)
            if verdict.accepted:
                kept.append(frame)
        if len(kept) == len(frames):
            return datagram
        return b"".join(kept) or None

    @property
    def rejected(self) -> int:
        return sum(n for v, n in self.counts.items() if not v.accepted)

    def _count(self, verdict: Verdict) -> None:
        self.counts[verdict] += 1
        if not verdict.accepted and self.counts[verdict] == 1:
            self._log.warning(
                "%s: dropped a frame (%s); further ones are counted, not logged", self.name, verdict.value
            )
