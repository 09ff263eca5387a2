"""What an agent process's transit guard knows of the aircraft other processes fly.

`gcs agent` flies its own aircraft; the others are flown elsewhere, and before the mission their
states were never on the bus, so its transit guard kept its aircraft clear of nobody. Now, every
period until the mission starts, each agent process publishes its aircraft's states on its bus
keys (the mission's own channel, the formation frame, no command) and reads every other
aircraft's newest state, kept within the bus's stale bound; the transit guard keeps clear of
those as of aircraft it does not steer (their measured velocity, the whole row).

Only before the mission: from its first tick each aircraft in the mission publishes there anyway,
and states published beside the tick's would reach other processes at times of their own, so
the landing spots (placed from the states of a tick) would no longer be the same in every
process. So an aircraft moving aside before it lands (CLEARING) in one process is not seen in
transit by another (docs/safety.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import paper_to_ned
from gcs.agents.kinematics import MissionFrame, NeighbourState
from gcs.flight.zenoh_exchange import ZenohExchange
from gcs.vehicle.state_machine import Vehicle

F64 = NDArray[np.float64]
_NO_COMMAND = np.zeros(3)


class TransitPeers:
    def __init__(
        self, exchange: ZenohExchange, frame: MissionFrame, reader: str, peers: tuple[str, ...]
    ) -> None:
        """`reader`: one of this process's aircraft (each hears the same others); `peers`: the
        aircraft other processes fly."""
        self._exchange, self._frame, self._reader, self._peers = exchange, frame, reader, peers
        self._stale_s = exchange.session.config.stale_after_s

    def exchange(self, t_s: float, vehicles: dict[str, Vehicle]) -> dict[str, tuple[F64, F64]]:
        """Publish own states of period `t_s`; the peers' fresh (position, velocity), common NED."""
        for name, v in vehicles.items():
            pos, vel = v.telemetry.pos_ned_m, v.telemetry.vel_ned_m_s
            if pos is not None and vel is not None:
                kin = self._frame.from_ned(np.asarray(pos), np.asarray(vel))
                self._exchange.publish(name, t_s, NeighbourState(kin.pos_m, kin.vel_m_s, _NO_COMMAND, t_s))
        seen = {}
        for name in self._peers:
            state = self._exchange.latest(self._reader, name)
            if state is not None and t_s - state.stamp_s <= self._stale_s:
                pos, vel = np.array(state.pos_m), np.array(state.vel_m_s)
                seen[name] = (self._frame.to_ned(pos), paper_to_ned(vel))
        return seen
