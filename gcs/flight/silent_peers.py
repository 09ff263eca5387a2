"""`gcs agent`: an aircraft it steers by fell silent on the bus, so it lands.

In one process the flight sees every vehicle, and an aircraft lost in the mission lands those
that steer by it (`gcs.flight.lost_leaders`). An agent process sees only its own vehicle: the
others are their states on the bus. So the same rule is applied to silence: an aircraft this
one steers by (`lost_leaders.dependents`: a follower's cluster leader, everyone's l0) whose
state has not arrived for the mission's `[link] lost_after_s`, as long as a vehicle's link may be
silent before it is lost, is taken as lost (its agent killed, its computer down, the bus cut),
and this aircraft lands. Until then the laws fly on the last states received, by the bus's
stale-neighbour rules (leaders hold their last command, followers use the neighbours they still
hear): a router restarted within that time loses nobody.
"""

from __future__ import annotations

from collections.abc import Callable

from gcs.bus.payload import AgentState
from gcs.control.hierarchy import Hierarchy
from gcs.flight.lost_leaders import dependents


class SilentPeerWatch:
    def __init__(
        self, aircraft: str, names: tuple[str, ...], exogenous: str, hierarchy: Hierarchy,
        latest: Callable[[str], AgentState | None], lost_after_s: float,
    ) -> None:  # fmt: skip
        """`latest(name)`: the newest state of `name` this agent received."""
        self.aircraft = aircraft
        self.steers_by = tuple(
            n for n in names if n != aircraft and aircraft in dependents(n, exogenous, hierarchy)
        )
        self._latest = latest
        self._lost_after_s = lost_after_s

    def silent(self, t_s: float, mission_start_s: float) -> tuple[str, float] | None:
        """The first aircraft it steers by that has been silent too long, and for how long."""
        for name in self.steers_by:
            state = self._latest(name)
            heard_s = mission_start_s if state is None else max(state.stamp_s, mission_start_s)
            if t_s - heard_s > self._lost_after_s:
                return name, t_s - heard_s
        return None
