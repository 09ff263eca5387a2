"""What an agent process's transit guard knows of the aircraft other processes fly.

`gcs agent` flies its own aircraft; the others are flown elsewhere. Every period outside the
mission's ticks (before the mission: take-off and the way to the start point; after it: moving
aside to land and the descent), each agent process publishes its aircraft's states on their
transit keys (gcs.bus.transit_channel: the formation frame, no command) and reads every other
aircraft's state (in lockstep the same in every run), kept within the bus's stale bound; the
transit guard keeps clear of those as of aircraft it does not steer (their measured velocity,
the whole row). In the mission each aircraft's state is on the mission's keys, and the
separation guard keeps the pairs apart.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import paper_to_ned
from gcs.agents.kinematics import MissionFrame
from gcs.bus.payload import AgentState
from gcs.bus.transit_channel import TransitBoard
from gcs.vehicle.state_machine import Vehicle

F64 = NDArray[np.float64]
_NO_COMMAND = (0.0, 0.0, 0.0)


class TransitPeers:
    def __init__(
        self, board: TransitBoard, frame: MissionFrame, peers: tuple[str, ...], stale_s: float
    ) -> None:
        """`peers`: the aircraft other processes fly; a state older than `stale_s` is not used."""
        self._board, self._frame, self._peers, self._stale_s = board, frame, peers, stale_s

    async def exchange(self, t_s: float, vehicles: dict[str, Vehicle]) -> dict[str, tuple[F64, F64]]:
        """Publish own states of period `t_s`; the peers' fresh (position, velocity), common NED."""
        for name, v in vehicles.items():
            pos, vel = v.telemetry.pos_ned_m, v.telemetry.vel_ned_m_s
            if pos is not None and vel is not None:
                kin = self._frame.from_ned(np.asarray(pos), np.asarray(vel))
                self._board.publish(AgentState.of(name, t_s, kin.pos_m, kin.vel_m_s, _NO_COMMAND))
        seen = {}
        for name, state in (await self._board.states_before(self._peers, t_s)).items():
            if t_s - state.stamp_s <= self._stale_s:
                pos, vel = np.array(state.pos_m), np.array(state.vel_m_s)
                seen[name] = (self._frame.to_ned(pos), paper_to_ned(vel))
        return seen
