"""Decoded JSON channels of a flight: each agent's law internals and commanded input."""

from __future__ import annotations

from typing import Any

import numpy as np

AGENT_SCHEMA = {
    "type": "object",
    "properties": {
        "t_s": {"type": "number"},
        "pos_m": {"type": "array", "items": {"type": "number"}},
        "vel_m_s": {"type": "array", "items": {"type": "number"}},
        "u_m_s2": {"type": "array", "items": {"type": "number"}},
        "thrust": {"type": "number"},
        "limited": {"type": "boolean"},
        "internals": {"type": "object"},
    },
    "required": ["t_s", "pos_m", "vel_m_s", "u_m_s2"],
}


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def record_tick(recorder: Any, t_s: float, tick: Any) -> None:
    for name, out in tick.outputs.items():
        own = tick.own[name]
        recorder.json(
            f"/agent/{name}/control",
            "gcs.AgentControl",
            AGENT_SCHEMA,
            t_s,
            {
                "t_s": t_s,
                "pos_m": own.pos_m.tolist(),
                "vel_m_s": own.vel_m_s.tolist(),
                "u_m_s2": out.u_m_s2.tolist(),
                "thrust": tick.thrust.get(name),
                "limited": tick.limited.get(name),
                "internals": _plain(out.internals),
            },
        )
