"""Each aircraft's error now, for the supervisor's live table (`gcs fly --distributed`).

The figures are the ones the flight's objectives judge, per aircraft and as its own agent saw
them at its latest tick: a cluster leader's formation error (`gcs.analysis.metrics.
formation_error`, for that leader alone), a follower's velocity error against its cluster
leader. The other aircraft's states are the ones the agent received (its neighbours', else the
separation guard's peers); without one, the error is not known (None). l0 has neither.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.control.hierarchy import Hierarchy
from gcs.flight.formation_step import TickResult


@dataclass(frozen=True)
class LiveError:
    formation_m: float | None = None  # a cluster leader: max over axes |p_i − Δ_i + mean(Δ) − p_l0|
    velocity_m_s: float | None = None  # a follower: |v_f − v_leader|


def live_error(name: str, tick: TickResult | None, hierarchy: Hierarchy, l0: str) -> LiveError:
    if tick is None or name not in tick.kinematics:
        return LiveError()
    own = tick.kinematics[name]
    if name in hierarchy.leader_names:
        i = hierarchy.leader_names.index(name)
        state = _state_of(l0, name, tick)
        if state is None:
            return LiveError()
        shape = hierarchy.offsets_m[i] - hierarchy.formation_center_m
        return LiveError(formation_m=float(np.max(np.abs(own.pos_m - shape - state[0]))))
    if name in hierarchy.follower_names:
        f = hierarchy.follower_names.index(name)
        leader = hierarchy.leader_names[hierarchy.leader_of_follower[f]]
        state = _state_of(leader, name, tick)
        if state is None:
            return LiveError()
        return LiveError(velocity_m_s=float(np.linalg.norm(own.vel_m_s - state[1])))
    return LiveError()


def _state_of(other: str, by: str, tick: TickResult) -> tuple[np.ndarray, np.ndarray] | None:
    """(position, velocity) of `other` as the agent flying `by` had it at this tick."""
    if other in tick.kinematics:  # flown in this process: what it measured
        k = tick.kinematics[other]
        return k.pos_m, k.vel_m_s
    seen = tick.seen.get(by, {}).get(other)
    if seen is not None:
        return seen.pos_m, seen.vel_m_s
    peer = (tick.guard_peers or {}).get(other)
    return None if peer is None else (peer.pos_m, peer.vel_m_s)
