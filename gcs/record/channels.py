"""Decoded JSON channels of a flight, built on the recorder's writer thread.

Per control tick and agent: `/agent/<name>/control` (its own kinematics, its input u and the
law's internals), `/agent/<name>/bus` (the neighbour states it received) and
`/agent/<name>/setpoint` (the attitude and thrust sent). Together they are exactly what
`gcs replay` needs to recompute every setpoint. Per period and vehicle:
`/vehicle/<name>/telemetry`, the decoded telemetry the state machine flew on.

Floats are written with Python's repr, which round-trips exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np

from gcs.record import schemas
from gcs.record.recorder import JsonMessage
from gcs.vehicle.telemetry import VehicleTelemetry

_TELEMETRY_FIELDS = tuple(f.name for f in dataclasses.fields(VehicleTelemetry))  # flat: floats, tuples


def plain(value: Any) -> Any:
    """numpy (and nested dicts of it) to JSON-ready Python values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return list(value)
    return value


def neighbour_json(state: Any) -> dict[str, Any]:
    return {
        "pos_m": state.pos_m.tolist(),
        "vel_m_s": state.vel_m_s.tolist(),
        "u_m_s2": np.asarray(state.u_m_s2).tolist(),
        "stamp_s": float(state.stamp_s),
        "stale": bool(state.stale),
    }


def tick_messages(t_s: float, tau_s: float, tick: Any) -> Iterator[JsonMessage]:
    """One `TickResult`: control, bus inbox and setpoint of every agent that flew this tick."""
    batch = list(tick.outputs)  # the row order of this tick's attitude_setpoint call
    for index, name in enumerate(batch):
        own, out = tick.own[name], tick.outputs[name]
        internals = plain(out.internals)
        yield (
            f"/agent/{name}/control", "gcs.AgentControl", schemas.AGENT_CONTROL, t_s,
            {
                "t_s": t_s, "tau_s": tau_s, "pos_m": own.pos_m.tolist(), "vel_m_s": own.vel_m_s.tolist(),
                "u_m_s2": out.u_m_s2.tolist(), "saturated": bool(internals.get("saturated", False)),
                "internals": internals,
            },
        )  # fmt: skip
        received = {n: neighbour_json(s) for n, s in tick.seen.get(name, {}).items()}
        yield f"/agent/{name}/bus", "gcs.BusInbox", schemas.BUS_INBOX, t_s, {"t_s": t_s, "received": received}
        if name in tick.q_wxyz:
            yield (
                f"/agent/{name}/setpoint", "gcs.AttitudeSetpoint", schemas.SETPOINT, t_s,
                {
                    "t_s": t_s, "q_wxyz": tick.q_wxyz[name].tolist(), "thrust": tick.thrust[name],
                    "limited": tick.limited[name], "batch_index": index, "batch_size": len(batch),
                },
            )  # fmt: skip


def telemetry_messages(t_s: float, snapshot: list[tuple[str, str, Any]]) -> Iterator[JsonMessage]:
    """(name, phase, VehicleTelemetry) per vehicle, as the state machine saw it this period."""
    for name, phase, tel in snapshot:
        obj = {"t_s": t_s, "phase": phase, **{f: getattr(tel, f) for f in _TELEMETRY_FIELDS}}
        yield f"/vehicle/{name}/telemetry", "gcs.VehicleTelemetry", schemas.VEHICLE_TELEMETRY, t_s, obj
