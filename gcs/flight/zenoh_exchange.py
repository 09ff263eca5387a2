"""The flight's state exchange over the zenoh bus: one bus per agent, on one session."""

from __future__ import annotations

import contextlib

import numpy as np

from gcs.agents.kinematics import NeighbourState
from gcs.bus.payload import AgentState
from gcs.bus.zenoh_bus import BusConfig, ZenohSession


class ZenohExchange:
    """Each agent publishes on its own key and subscribes to its graph neighbours only.

    A neighbour already stale (silent longer than the bus's bound, e.g. a lost aircraft) is not
    waited for, so a dead peer costs nothing per tick; a live one is waited for up to
    `wait_s` of wall time, which in lockstep makes every agent compute from this tick's states.
    """

    def __init__(self, session: ZenohSession, neighbours: dict[str, tuple[str, ...]], wait_s: float):
        self._session = session
        self._wait_s = wait_s
        self._stale_s = session.config.stale_after_s
        self._buses = {name: session.bus(name) for name in neighbours}
        for name, nbrs in neighbours.items():
            self._buses[name].subscribe(nbrs)

    def publish(self, name: str, stamp_s: float, state: NeighbourState) -> None:
        self._buses[name].publish(AgentState.of(name, stamp_s, state.pos_m, state.vel_m_s, state.u_m_s2))

    async def gather(self, agent: str, names: tuple[str, ...], stamp_s: float) -> dict[str, NeighbourState]:
        bus = self._buses[agent]
        alive = []
        for n in names:
            last = bus.latest(n)
            if last is None or stamp_s - last.stamp_s <= self._stale_s:
                alive.append(n)
        seen = await bus.gather(alive, stamp_s, self._wait_s) if alive else {}
        out = {}
        for n in names:
            view = seen.get(n)
            state = view.state if view is not None else bus.latest(n)
            if state is None:
                continue
            stale = view.stale if view is not None else True
            out[n] = NeighbourState(
                np.asarray(state.pos_m), np.asarray(state.vel_m_s), np.asarray(state.u_m_s2),
                state.stamp_s, stale,
            )  # fmt: skip
        return out


async def open_zenoh_exchange(
    stack: contextlib.AsyncExitStack, neighbours: dict[str, tuple[str, ...]], lockstep: bool,
    config: BusConfig | None = None,
) -> ZenohExchange:  # fmt: skip
    session = ZenohSession(config or BusConfig())
    stack.callback(session.close)
    # Lockstep waits long enough for any loaded machine; real time must not miss its period.
    return ZenohExchange(session, neighbours, wait_s=0.5 if lockstep else 0.005)
