"""`gcs agent`: an aircraft its aircraft steer by fell silent on the bus, so they land.

In one process the flight sees every vehicle, and an aircraft lost in the mission lands those
that steer by it (`gcs.flight.lost_leaders`). An agent process sees only its own vehicles (one,
or a group with `--aircraft` given several times): the others are their states on the bus. So
the same rule is applied to silence: an aircraft flown elsewhere that some of this process's
aircraft steer by (`lost_leaders.dependents`: a follower's cluster leader, everyone's l0) whose
state has not arrived for the mission's `[link] lost_after_s`, as long as a vehicle's link may be
silent before it is lost, is taken as lost (its agent killed, its computer down, the bus cut),
and those of this process's aircraft that steer by it land; the rest of the group flies on.
Until then the laws fly on the last states received, by the bus's stale-neighbour rules
(leaders hold their last command, followers use the neighbours they still hear): a router
restarted within that time loses nobody.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gcs.bus.payload import AgentState
from gcs.control.hierarchy import Hierarchy
from gcs.flight.lost_leaders import dependents


@dataclass(frozen=True)
class SilentPeer:
    name: str  # the aircraft flown elsewhere that fell silent
    silent_s: float
    landing: tuple[str, ...]  # this process's aircraft that steer by it


class SilentPeerWatch:
    def __init__(
        self, aircraft: tuple[str, ...], names: tuple[str, ...], exogenous: str, hierarchy: Hierarchy,
        latest: Callable[[str], AgentState | None], lost_after_s: float,
    ) -> None:  # fmt: skip
        """`aircraft`: this process's; `latest(name)`: the newest state of `name` it received."""
        self.aircraft = aircraft
        followers = {
            n: tuple(a for a in aircraft if a in dependents(n, exogenous, hierarchy))
            for n in names
            if n not in aircraft
        }
        self._followers = {n: who for n, who in followers.items() if who}
        self.steers_by = tuple(self._followers)
        self._latest = latest
        self._lost_after_s = lost_after_s
        self._landed: set[str] = set()

    def silent(self, t_s: float, mission_start_s: float) -> SilentPeer | None:
        """The first aircraft steered by, not yet answered, that has been silent too long."""
        for name in self.steers_by:
            if name in self._landed:
                continue
            state = self._latest(name)
            heard_s = mission_start_s if state is None else max(state.stamp_s, mission_start_s)
            if t_s - heard_s > self._lost_after_s:
                self._landed.add(name)
                return SilentPeer(name, t_s - heard_s, self._followers[name])
        return None
