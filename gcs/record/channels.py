"""Decoded JSON channels of a flight, built in the recorder's writer process.

Per control tick and agent: `/agent/<name>/control` (its own kinematics, its input u and the
law's internals), `/agent/<name>/bus` (the neighbour states it received) and
`/agent/<name>/setpoint` (the attitude and thrust sent). Together they are exactly what
`gcs replay` needs to recompute every setpoint. Per period and vehicle:
`/vehicle/<name>/telemetry`, the decoded telemetry the state machine flew on.

Floats are written with Python's repr, which round-trips exactly.
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Iterator
from typing import Any

import numpy as np

from gcs.record import schemas
from gcs.record.recorder import JsonMessage
from gcs.vehicle.telemetry import VehicleTelemetry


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


# A tick as the loop ships it: per agent (name, predicted, compensated, guarded, internals'
# layout: (key, array shape or None), internals' other values in order, received (sender,
# stamp_s, stale)s, has a setpoint, thrust, limited, sample age or None), and every float
# array of the tick, in the order `tick_messages` takes them, as one float64 buffer.
PackedTick = tuple[list[tuple[Any, ...]], bytes]


def pack_tick(tick: Any) -> PackedTick:
    """The loop's side of `tick_messages`: a `TickResult` in a form that pickles cheaply.

    Its ~150 small arrays would cost ~2 µs each to pickle one by one (a third of a millisecond
    a tick, on the loop); one buffer of them costs a few µs, and float64 bytes are exact.
    """
    arrays: list[Any] = []
    agents = []
    for name, out in tick.outputs.items():
        own = tick.own[name]
        predicted = tick.measured is not None
        compensated = tick.compensation is not None
        guarded = tick.guard is not None
        # only where the measurements were carried (to_tick hands the measurements back when no
        # sample had an age, as in lockstep: nothing new to record)
        carried = tick.at_tick is not None and tick.at_tick is not tick.measured and name in tick.at_tick
        if predicted:  # the vehicle's measurement first, then what the law acted on
            measured = tick.measured[name]
            arrays += (measured.pos_m, measured.vel_m_s)
        if compensated:
            arrays.append(tick.compensation[name])
        if guarded:
            arrays.append(tick.guard[name])
        if carried:
            arrays += (tick.at_tick[name].pos_m, tick.at_tick[name].vel_m_s)
        arrays += (own.pos_m, own.vel_m_s, out.u_m_s2)
        layout, scalars = [], []
        for key, value in out.internals.items():
            if isinstance(value, np.ndarray) and value.dtype.kind == "f":
                layout.append((key, value.shape))
                arrays.append(value.ravel())
            else:
                layout.append((key, None))
                scalars.append(value)
        received = []
        for sender, state in tick.seen.get(name, {}).items():
            arrays += (state.pos_m, state.vel_m_s, state.u_m_s2)
            received.append((sender, float(state.stamp_s), bool(state.stale)))
        q = tick.q_wxyz.get(name)
        if q is not None:
            arrays.append(q)
        peers = getattr(tick, "guard_peers", None) or {}
        for kin in peers.values():
            arrays += (kin.pos_m, kin.vel_m_s)
        agents.append(
            (name, predicted, compensated, guarded, layout, scalars, received, q is not None,
             tick.thrust.get(name), tick.limited.get(name),
             None if tick.sample_age_s is None else tick.sample_age_s.get(name), list(peers), carried)
        )  # fmt: skip
    flat = np.concatenate(arrays, dtype=np.float64) if arrays else np.empty(0)
    return agents, flat.tobytes()


def tick_messages(t_s: float, tau_s: float, packed: PackedTick) -> Iterator[JsonMessage]:
    """One tick (`pack_tick`): control, bus inbox and setpoint of every agent that flew it."""
    agents, buffer = packed
    values = np.frombuffer(buffer).tolist()
    at = 0

    def take(n: int) -> list[float]:
        nonlocal at
        at += n
        return values[at - n : at]

    batch_size = len(agents)  # the rows of this tick's attitude_setpoint call, in order
    for index, agent in enumerate(agents):
        name, predicted, compensated, guarded, layout, scalars, received, has_setpoint, thrust = agent[:9]
        limited, age, peer_names, carried = agent[9:]
        measured = (take(3), take(3)) if predicted else None
        compensation = take(3) if compensated else None
        guard = take(3) if guarded else None
        at_tick = (take(3), take(3)) if carried else None
        pos, vel, u = take(3), take(3), take(3)
        internals: dict[str, Any] = {}
        others = iter(scalars)
        for key, shape in layout:
            if shape is None:
                internals[key] = plain(next(others))
            elif len(shape) == 1:
                internals[key] = take(shape[0])
            else:
                internals[key] = np.reshape(take(int(np.prod(shape))), shape).tolist()
        control = {
            "t_s": t_s, "tau_s": tau_s, "pos_m": pos, "vel_m_s": vel, "u_m_s2": u,
            "saturated": bool(internals.get("saturated", False)), "internals": internals,
        }  # fmt: skip
        if measured is not None:  # pos_m, vel_m_s: the vehicle's; predicted_*: the law's input
            control |= {"pos_m": measured[0], "vel_m_s": measured[1], "predicted_pos_m": pos,
                        "predicted_vel_m_s": vel}  # fmt: skip
        if compensation is not None:  # u − d̂ went to the attitude mapping
            control["disturbance_m_s2"] = compensation
        if guard is not None:  # u + Δu was flown (the separation guard's Δu, zero if untouched)
            control["guard_m_s2"] = guard
        if age is not None:  # the prediction carried the measurement from this long ago
            control["sample_age_s"] = age
        if at_tick is not None:  # the measurement carried to this tick: what the figures of merit judged
            control |= {"at_tick_pos_m": at_tick[0], "at_tick_vel_m_s": at_tick[1]}
        yield f"/agent/{name}/control", "gcs.AgentControl", schemas.AGENT_CONTROL, t_s, control
        inbox = {
            sender: {"pos_m": take(3), "vel_m_s": take(3), "u_m_s2": take(3), "stamp_s": s, "stale": stale}
            for sender, s, stale in received
        }  # fmt: skip
        bus: dict[str, Any] = {"t_s": t_s, "received": inbox}
        setpoint = None
        if has_setpoint:
            setpoint = {
                "t_s": t_s, "q_wxyz": take(4), "thrust": thrust, "limited": limited,
                "batch_index": index, "batch_size": batch_size,
            }  # fmt: skip
        if peer_names:  # `gcs agent`: the others as its guard saw them (replay guards it against these)
            bus["guard_peers"] = {p: {"pos_m": take(3), "vel_m_s": take(3)} for p in peer_names}
        yield f"/agent/{name}/bus", "gcs.BusInbox", schemas.BUS_INBOX, t_s, bus
        if setpoint is not None:
            yield f"/agent/{name}/setpoint", "gcs.AttitudeSetpoint", schemas.SETPOINT, t_s, setpoint
    if at != len(values):  # the packing and this disagree: no message of this tick is written
        raise ValueError(f"tick at t = {t_s} s: {len(values)} values packed, {at} taken")


TELEMETRY_FIELDS = tuple(f.name for f in dataclasses.fields(VehicleTelemetry))  # flat: floats, tuples
telemetry_values = operator.attrgetter(*TELEMETRY_FIELDS)  # the loop's side: one C call per vehicle


def telemetry_messages(t_s: float, rows: list[tuple[str, str, tuple[Any, ...]]]) -> Iterator[JsonMessage]:
    """(name, phase, telemetry_values(tel)) per vehicle, as the state machine saw it this period."""
    for name, phase, values in rows:
        obj = {"t_s": t_s, "phase": phase, **dict(zip(TELEMETRY_FIELDS, values, strict=True))}
        yield f"/vehicle/{name}/telemetry", "gcs.VehicleTelemetry", schemas.VEHICLE_TELEMETRY, t_s, obj
