"""The recorded control ticks, in recorded order, rebuilt from the `/agent/<name>/*` channels."""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.agents.controllers import AgentOutput
from gcs.agents.kinematics import Kinematics, NeighbourState
from gcs.flight.formation_step import TickResult
from gcs.record.reader import RecordedMessage, RecordingTruncated, read_messages

log = logging.getLogger(__name__)
F64 = NDArray[np.float64]
_PARTS = ("control", "bus", "setpoint")


@dataclass(frozen=True)
class AgentTick:
    """One agent's recorded tick: its inputs (own, seen) and what it commanded."""

    name: str
    own: Kinematics  # what the law acted on
    seen: dict[str, NeighbourState]
    u_m_s2: F64
    internals: dict[str, Any]
    q_wxyz: F64
    thrust: float
    limited: bool
    measured: Kinematics | None = None  # the vehicle's, when the law acted on a prediction
    disturbance_m_s2: F64 | None = None  # d̂, when u − d̂ was sent
    guard_m_s2: F64 | None = None  # the separation guard's Δu, when u + Δu was flown
    guard_peers: dict[str, Kinematics] | None = None  # `gcs agent`: the others its guard kept clear of
    at_tick: Kinematics | None = None  # the measurement carried to this tick (the figures of merit's)


@dataclass(frozen=True)
class RecordedTick:
    t_s: float
    tau_s: float
    agents: tuple[AgentTick, ...]  # in the row order of the tick's attitude mapping
    # How many agents each process computed together, in `agents` order: () all in one call
    # (`gcs fly`); (1, 1, 1) each alone (`gcs agent`s, merged); (2, 1) a group agent of two and
    # one alone
    batches: tuple[int, ...] = ()

    @property
    def separate(self) -> bool:
        """Computed by more than one process (a merged distributed flight)."""
        return len(self.batches) > 1

    def split(self) -> list[RecordedTick]:
        """Each process's share of the tick, as it computed it."""
        if len(self.batches) <= 1:
            return [self]
        out, at = [], 0
        for size in self.batches:
            out.append(dataclasses.replace(self, agents=self.agents[at : at + size], batches=()))
            at += size
        return out

    def as_tick_result(self) -> TickResult:
        predicted = all(a.measured is not None for a in self.agents)
        return TickResult(
            own={a.name: a.own for a in self.agents},
            seen={a.name: a.seen for a in self.agents},
            outputs={a.name: AgentOutput(a.u_m_s2, a.internals) for a in self.agents},
            q_wxyz={a.name: a.q_wxyz for a in self.agents},
            thrust={a.name: a.thrust for a in self.agents},
            limited={a.name: a.limited for a in self.agents},
            measured={a.name: a.measured for a in self.agents} if predicted else None,  # type: ignore[misc]
            compensation={a.name: a.disturbance_m_s2 for a in self.agents}  # type: ignore[misc]
            if all(a.disturbance_m_s2 is not None for a in self.agents)
            else None,
            guard={a.name: a.guard_m_s2 for a in self.agents}  # type: ignore[misc]
            if all(a.guard_m_s2 is not None for a in self.agents)
            else None,
            at_tick={a.name: a.at_tick for a in self.agents}  # type: ignore[misc]
            if all(a.at_tick is not None for a in self.agents)
            else None,
        )


def _vec(values: list[float]) -> F64:
    return np.asarray(values, dtype=np.float64)


def _agent(name: str, parts: dict[str, dict[str, Any]]) -> tuple[int, int, AgentTick]:
    c, b, s = (parts[p] for p in _PARTS)
    seen = {
        n: NeighbourState(_vec(v["pos_m"]), _vec(v["vel_m_s"]), _vec(v["u_m_s2"]), v["stamp_s"], v["stale"])
        for n, v in b["received"].items()
    }
    measured = Kinematics(_vec(c["pos_m"]), _vec(c["vel_m_s"]))
    if "predicted_pos_m" in c:
        own, measured_kin = Kinematics(_vec(c["predicted_pos_m"]), _vec(c["predicted_vel_m_s"])), measured
    else:
        own, measured_kin = measured, None
    tick = AgentTick(
        name, own, seen, _vec(c["u_m_s2"]), c.get("internals", {}), _vec(s["q_wxyz"]), s["thrust"],
        s["limited"], measured_kin, _vec(c["disturbance_m_s2"]) if "disturbance_m_s2" in c else None,
        _vec(c["guard_m_s2"]) if "guard_m_s2" in c else None,
        {n: Kinematics(_vec(v["pos_m"]), _vec(v["vel_m_s"])) for n, v in b["guard_peers"].items()}
        if "guard_peers" in b
        else None,
        Kinematics(_vec(c["at_tick_pos_m"]), _vec(c["at_tick_vel_m_s"])) if "at_tick_pos_m" in c else None,
    )  # fmt: skip
    return s["batch_index"], s["batch_size"], tick


def _assemble(t_s: float, parts: dict[str, dict[str, dict[str, Any]]]) -> RecordedTick | None:
    """One tick: one batch of all its agents (one process), or a batch per process (`gcs
    agent`s, merged); None if some agent's messages of the tick are missing.

    A process records its batch's rows in order, 0 to size − 1, and a merged file keeps each
    part's messages of one instant together, in part order (`gcs.record.merge`): so the agents,
    in the order they were recorded, are runs that each start at row 0."""
    complete = {n: p for n, p in parts.items() if all(k in p for k in _PARTS)}
    rows = [_agent(n, p) for n, p in complete.items()]
    if not rows:
        return None
    tau = next(iter(complete.values()))["control"]["tau_s"]
    batches, at = [], 0
    while at < len(rows):
        size = rows[at][1]
        run = rows[at : at + size]
        if len(run) != size or [(r[0], r[1]) for r in run] != [(i, size) for i in range(size)]:
            return None
        batches.append(size)
        at += size
    ticks = tuple(r[2] for r in rows)
    return RecordedTick(t_s, tau, ticks, tuple(batches) if len(batches) > 1 else ())


def read_ticks(path: Path) -> Iterator[RecordedTick]:
    """Every complete recorded tick in order; a cut file raises `RecordingTruncated` at the cut."""
    return ticks_of(read_messages(path, strict=True))


def ticks_of(messages: Iterable[RecordedMessage]) -> Iterator[RecordedTick]:
    """The ticks among a recording's messages (the others are passed over)."""
    current = 0.0
    parts: dict[str, dict[str, dict[str, Any]]] = {}
    skipped = 0
    try:
        for msg in messages:
            if not msg.topic.startswith("/agent/"):
                continue
            _, _, name, part = msg.topic.split("/", 3)
            if part not in _PARTS:
                continue
            obj = json.loads(msg.data)
            if obj["t_s"] != current:
                if parts:
                    tick = _assemble(current, parts)
                    skipped += tick is None
                    if tick is not None:
                        yield tick
                current, parts = obj["t_s"], {}
            parts.setdefault(name, {})[part] = obj
    except RecordingTruncated:
        if parts and (tick := _assemble(current, parts)) is not None:
            yield tick  # the last tick before the cut, if it was recorded whole
        raise
    finally:
        if skipped:
            log.warning("%d recorded ticks lack a control, bus or setpoint message; skipped", skipped)
    if parts and (tick := _assemble(current, parts)) is not None:
        yield tick
