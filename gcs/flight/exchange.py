"""An in-memory state exchange: the same contract as the zenoh bus, for tests and replay."""

from __future__ import annotations

from gcs.agents.kinematics import NeighbourState


class MemoryExchange:
    def __init__(self, stale_after_s: float = 0.5) -> None:
        self._latest: dict[str, NeighbourState] = {}
        self.stale_after_s = stale_after_s

    def publish(self, name: str, stamp_s: float, state: NeighbourState) -> None:
        self._latest[name] = state

    async def gather(self, agent: str, names: tuple[str, ...], stamp_s: float) -> dict[str, NeighbourState]:
        out = {}
        for name in names:
            state = self._latest.get(name)
            if state is not None:
                stale = stamp_s - state.stamp_s > self.stale_after_s
                out[name] = NeighbourState(state.pos_m, state.vel_m_s, state.u_m_s2, state.stamp_s, stale)
        return out
