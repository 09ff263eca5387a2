"""The flight's state exchange over the zenoh bus: one bus per agent, on one session."""

from __future__ import annotations

import contextlib
import logging
import time

import numpy as np

from gcs.agents.kinematics import NeighbourState
from gcs.bus.payload import AgentState
from gcs.bus.wire_time import wire_time_for
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.clock import WallClock

log = logging.getLogger(__name__)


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
        self._converted: dict[str, tuple[AgentState, NeighbourState]] = {}
        self.late = 0  # gathers that gave up waiting for some live neighbour's state of the tick
        for name, nbrs in neighbours.items():
            self._buses[name].subscribe(nbrs)

    @property
    def session(self) -> ZenohSession:
        return self._session

    def latest(self, agent: str, name: str) -> AgentState | None:
        """The newest state of `name` that reached `agent`'s bus (None: none yet)."""
        return self._buses[agent].latest(name)

    def publish(self, name: str, stamp_s: float, state: NeighbourState) -> None:
        self._buses[name].publish(AgentState.of(name, stamp_s, state.pos_m, state.vel_m_s, state.u_m_s2))

    async def gather(self, agent: str, names: tuple[str, ...], stamp_s: float) -> dict[str, NeighbourState]:
        return (await self.gather_all({agent: names}, stamp_s))[agent]

    async def gather_all(
        self, requests: dict[str, tuple[str, ...]], stamp_s: float
    ) -> dict[str, dict[str, NeighbourState]]:
        """Each agent's neighbours as of this tick: {agent: {neighbour: state}}.

        Only an agent whose live neighbours have not all published this tick waits (in
        lockstep: for peers in other processes); the rest is read at once, and each
        neighbour's state becomes arrays once however many agents read it. The wait is one
        `wait_s` for the whole tick, however many of this process's agents wait (a group agent
        waiting its 5 real-time ms once per aircraft ran its six aircraft at 25 Hz).
        """
        seen = {}
        deadline = time.monotonic() + self._wait_s
        for agent, names in requests.items():
            bus = self._buses[agent]
            alive = [
                n for n in names if (last := bus.latest(n)) is None or stamp_s - last.stamp_s <= self._stale_s
            ]
            if alive and not bus.complete(alive, stamp_s):
                if (left_s := deadline - time.monotonic()) > 0:
                    await bus.gather(alive, stamp_s, left_s)
                if not bus.complete(alive, stamp_s):
                    self.late += 1
                    log.debug("%s at %.3f s: no state of this tick from %s", agent, stamp_s,
                              [n for n in alive if not bus.complete([n], stamp_s)])  # fmt: skip
            seen[agent] = {n: self._as_arrays(state, stamp_s) for n in names if (state := bus.latest(n))}
        return seen

    def _as_arrays(self, state: AgentState, stamp_s: float) -> NeighbourState:
        stale = stamp_s - state.stamp_s > self._stale_s
        known = self._converted.get(state.name)
        if known is None or known[0] is not state or known[1].stale is not stale:
            arrays = [np.array(v) for v in (state.pos_m, state.vel_m_s, state.u_m_s2)]
            for a in arrays:
                a.flags.writeable = False  # shared by every agent that reads this state
            known = self._converted[state.name] = (state, NeighbourState(*arrays, state.stamp_s, stale))
        return known[1]


async def open_zenoh_exchange(
    stack: contextlib.AsyncExitStack, neighbours: dict[str, tuple[str, ...]], lockstep: bool,
    config: BusConfig | None = None,
) -> ZenohExchange:  # fmt: skip
    # the flight's own clock: simulated in lockstep, else the monotonic wall clock
    session = ZenohSession(config or BusConfig(), wire_time=wire_time_for(lockstep, WallClock()))
    stack.callback(session.close)
    # Lockstep waits long enough for any loaded machine; real time must not miss its period.
    return ZenohExchange(session, neighbours, wait_s=0.5 if lockstep else 0.005)
