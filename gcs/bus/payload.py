"""AgentState and its versioned binary encoding (docs/bus.md is the normative description).

Binary (struct) rather than JSON: a fixed 86-byte header-plus-floats encodes and decodes in
about a microsecond and carries float64 exactly, so a lockstep flight stays bit-for-bit
reproducible through the bus.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

# 2: a real-time stamp travels in UTC (gcs.bus.wire_time); 1 carried each sender's monotonic clock
PAYLOAD_VERSION = 2
MAGIC = b"AS"
_HEADER = struct.Struct("<2sBBH")  # magic, version, flags (0), name length in bytes
_BODY = struct.Struct("<10d")  # stamp_s, pos_m[3], vel_m_s[3], u_m_s2[3]
_FORBIDDEN_IN_NAME = set("/*$?#")  # zenoh key-expression syntax


class BusPayloadError(ValueError):
    """A payload that is not a valid AgentState of a version we read."""


def check_agent_name(name: str) -> str:
    if not name or _FORBIDDEN_IN_NAME & set(name):
        raise ValueError(f"agent name {name!r} must be non-empty and free of / * $ ? #")
    return name


@dataclass(frozen=True)
class AgentState:
    """One agent's state in the paper frame (ENU, z up), stamped in its flight's time.

    u_m_s2 is the agent's commanded virtual input (3.1): the exogenous leader l0 publishes its
    current one, leaders' followers need their leader's velocity.
    """

    name: str
    stamp_s: float
    pos_m: Vec3
    vel_m_s: Vec3
    u_m_s2: Vec3
    version: int = PAYLOAD_VERSION

    @classmethod
    def of(
        cls,
        name: str,
        stamp_s: float,
        pos_m: Sequence[float],
        vel_m_s: Sequence[float],
        u_m_s2: Sequence[float],
    ) -> AgentState:
        """From any float sequences (numpy arrays included)."""
        return cls(name, float(stamp_s), _vec3(pos_m), _vec3(vel_m_s), _vec3(u_m_s2))


def _vec3(v: Sequence[float]) -> Vec3:
    tolist = getattr(v, "tolist", None)  # a numpy array: its floats in one call
    x, y, z = tolist() if tolist is not None else (float(c) for c in v)
    return (float(x), float(y), float(z))


def encode(state: AgentState) -> bytes:
    name = check_agent_name(state.name).encode("utf-8")
    return (
        _HEADER.pack(MAGIC, PAYLOAD_VERSION, 0, len(name))
        + _BODY.pack(state.stamp_s, *state.pos_m, *state.vel_m_s, *state.u_m_s2)
        + name
    )


def decode(data: bytes) -> AgentState:
    if len(data) < _HEADER.size + _BODY.size:
        raise BusPayloadError(f"agent state payload too short: {len(data)} bytes")
    magic, version, _flags, name_len = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise BusPayloadError(f"not an agent state payload (magic {magic!r})")
    if version != PAYLOAD_VERSION:
        raise BusPayloadError(f"agent state payload version {version}, this build reads {PAYLOAD_VERSION}")
    end = _HEADER.size + _BODY.size + name_len
    if len(data) != end:
        raise BusPayloadError(f"agent state payload is {len(data)} bytes, its header says {end}")
    f = _BODY.unpack_from(data, _HEADER.size)
    try:
        name = data[_HEADER.size + _BODY.size :].decode("utf-8")
    except UnicodeDecodeError as err:
        raise BusPayloadError("agent name is not UTF-8") from err
    return AgentState(name, f[0], f[1:4], f[4:7], f[7:10], version)
