"""The three kinds of agent: the exogenous leader l0, a cluster leader, a follower.

Each calls the same vectorised law as the ideal model, on its own local graph: row 0 is the
agent itself, the other rows its neighbours, and only row 0's result is used.

Missing or stale neighbours (docs/bus.md): a stale or absent peer contributes nothing, as if its
edge were cut (its row is filled so that its term is exactly zero); a stale or absent *leader*
(l0 for a cluster leader, the cluster leader for a follower) is replaced by the last state
received from it, so the agent holds its course rather than chase a frozen or missing value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.agents.kinematics import Kinematics, NeighbourState
from gcs.control.follower_law import (
    FollowerCommand,
    RiccatiGain,
    follower_adaptive_law,
    initial_alpha,
    riccati_gain,
)
from gcs.control.graph import EdgeList
from gcs.control.hierarchy import Hierarchy
from gcs.control.leader_law import leader_formation_input
from gcs.control.reference import HoldableReference, ReferenceCurve, tracking_input
from gcs.mission.model import LeaderLaw, Mission

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class AgentOutput:
    u_m_s2: F64  # the (3.1) input to fly, paper frame (saturated for followers)
    internals: dict[str, Any]  # the law's intermediate values, for the recorder


def _fresh(nbrs: dict[str, NeighbourState], name: str) -> bool:
    return name in nbrs and not nbrs[name].stale


def _star(n_neighbours: int, weights: list[float]) -> EdgeList:
    """Edges from each neighbour (rows 1..n) into the agent (row 0) only."""
    return EdgeList(
        n_neighbours + 1,
        np.zeros(n_neighbours, dtype=np.int64),
        np.arange(1, n_neighbours + 1, dtype=np.int64),
        np.asarray(weights, dtype=np.float64),
    )


class ExogenousLeaderAgent:
    """l0: flies the reference with its own tracker; needs nobody."""

    def __init__(self, mission: Mission) -> None:
        self.name = mission.exogenous.name
        self.neighbours: tuple[str, ...] = ()
        self._mission = mission
        self.reference = HoldableReference(ReferenceCurve(mission.reference))  # the operator holds it

    def command(self, t_s: float, own: Kinematics, _: dict[str, NeighbourState]) -> AgentOutput:
        ref = self.reference.at(t_s)
        kmv = self._mission.vehicle.drag_per_mass_1_s
        u = tracking_input(own.pos_m, own.vel_m_s, ref, self._mission.exogenous, kmv)
        return AgentOutput(u, {"ref_pos_m": ref.pos_m, "tracking_error_m": own.pos_m - ref.pos_m})


class LeaderAgent:
    """A cluster leader: law (3.3) over its leader neighbours, pinned to l0 when b_i > 0."""

    def __init__(self, mission: Mission, hierarchy: Hierarchy, index: int, law: LeaderLaw) -> None:
        h = hierarchy
        self.name = h.leader_names[index]
        edges = h.leader_edges
        mine = edges.receiver == index
        self._nbr_index = edges.sender[mine]
        self._nbr_names = tuple(h.leader_names[j] for j in self._nbr_index)
        self._edges = _star(len(self._nbr_index), list(edges.weight[mine]))
        self._b = np.array([h.b[index]] + [0.0] * len(self._nbr_index))
        self._offsets = h.offsets_m[np.concatenate([[index], self._nbr_index])]
        self._center = h.formation_center_m
        self._gains = mission.gains_for(law)
        self._l0 = mission.exogenous.name
        # Every leader reads l0's one message for the feedforward (docs/paper-notes.md).
        self.neighbours = (*self._nbr_names, self._l0)
        self._last_l0: NeighbourState | None = None
        self._group_blocks: dict[tuple[str, ...], _LeaderBlocks] = {}  # see leader_commands

    def command(self, t_s: float, own: Kinematics, nbrs: dict[str, NeighbourState]) -> AgentOutput:
        return leader_commands([self], t_s, {self.name: own}, {self.name: nbrs})[self.name]

    def _rows(
        self, own: Kinematics, nbrs: dict[str, NeighbourState]
    ) -> tuple[list[F64], list[F64], NeighbourState]:
        """This leader's star-graph rows (positions, velocities: itself, then each neighbour) and
        the l0 state it pins to."""
        if _fresh(nbrs, self._l0) or self._last_l0 is None:
            self._last_l0 = nbrs.get(self._l0) or NeighbourState(own.pos_m, own.vel_m_s, np.zeros(3))
        # An absent neighbour's row is placed exactly in formation with us: zero contribution.
        pos = [own.pos_m]
        vel = [own.vel_m_s]
        for k, n in enumerate(self._nbr_names, start=1):
            fresh = _fresh(nbrs, n)
            pos.append(nbrs[n].pos_m if fresh else own.pos_m - self._offsets[0] + self._offsets[k])
            vel.append(nbrs[n].vel_m_s if fresh else own.vel_m_s)
        return pos, vel, self._last_l0


@dataclass(frozen=True)
class _LeaderBlocks:
    """Leaders' star graphs side by side, as `_Blocks` for followers."""

    first_row: tuple[int, ...]
    edges: EdgeList
    b: F64
    offsets_m: F64


def _leader_blocks(leaders: tuple[LeaderAgent, ...]) -> _LeaderBlocks:
    first, edges = _side_by_side([a._edges for a in leaders])
    b = np.concatenate([a._b for a in leaders])
    offsets = np.concatenate([a._offsets for a in leaders])
    return _LeaderBlocks(first, edges, b, offsets)


def _side_by_side(stars: list[EdgeList]) -> tuple[tuple[int, ...], EdgeList]:
    """One graph made of the given graphs' rows one after the other; where each one starts."""
    first, recv, send, weight = [], [], [], []
    row = 0
    for star in stars:
        first.append(row)
        recv += [row + int(r) for r in star.receiver]
        send += [row + int(j) for j in star.sender]
        weight += [float(w) for w in star.weight]
        row += star.n_nodes
    edges = EdgeList(row, np.asarray(recv, np.int64), np.asarray(send, np.int64), np.asarray(weight))
    return tuple(first), edges


def _cached_blocks(group: list[Any], build: Callable[[tuple[Any, ...]], Any]) -> Any:
    # The graph depends only on who is in the group; its first member keeps it.
    cache = group[0]._group_blocks
    key = tuple(a.name for a in group)
    blocks = cache.get(key)
    if blocks is None:
        blocks = cache[key] = build(tuple(group))
    return blocks


def leader_commands(
    leaders: list[LeaderAgent], t_s: float, own: dict[str, Kinematics],
    seen: dict[str, dict[str, NeighbourState]],
) -> dict[str, AgentOutput]:  # fmt: skip
    """Every given cluster leader's command from one call of law (3.3), as `follower_commands`
    does for followers: each leader's star graph side by side, each pinned to its own l0 state.
    The leaders must share one law (gains)."""
    if not leaders:
        return {}
    blocks = _cached_blocks(leaders, _leader_blocks)
    n_rows = blocks.edges.n_nodes
    pos, vel, ref_pos, ref_vel, ff = (np.empty((n_rows, 3)) for _ in range(5))
    pinned = []
    for a, first in zip(leaders, blocks.first_row, strict=True):
        p, v, l0 = a._rows(own[a.name], seen[a.name])
        end = first + len(p)
        pos[first:end], vel[first:end] = p, v
        # l0's own commanded input is (K/m) v_d + v̇_d for identical airframes.
        ref_pos[first:end], ref_vel[first:end], ff[first:end] = l0.pos_m, l0.vel_m_s, l0.u_m_s2
        pinned.append(l0)
    first_agent = leaders[0]
    u = leader_formation_input(pos, vel, blocks.edges, blocks.b, blocks.offsets_m, first_agent._center,
                               ref_pos, ref_vel, ff, first_agent._gains)  # fmt: skip
    out = {}
    for a, first, l0 in zip(leaders, blocks.first_row, pinned, strict=True):
        mine = own[a.name]
        err = mine.pos_m - a._offsets[0] + a._center - l0.pos_m
        out[a.name] = AgentOutput(
            u[first], {"formation_error_m": err, "velocity_error_m_s": mine.vel_m_s - l0.vel_m_s}
        )
    return out


class FollowerAgent:
    """A follower: adaptive law (4.3)–(4.5) with its own α_f, β_f, integrated at the tick rate."""

    def __init__(self, mission: Mission, hierarchy: Hierarchy, index: int) -> None:
        h = hierarchy
        fg = mission.follower_gains
        self.name = h.follower_names[index]
        edges = h.follower_edges
        mine = edges.receiver == index
        self._nbr_names = tuple(h.follower_names[j] for j in edges.sender[mine])
        self._edges = _star(len(self._nbr_names), list(edges.weight[mine]))
        self._d = np.array([h.d[index]])
        self._leader = h.leader_names[h.leader_of_follower[index]]
        self._gains = fg
        self._riccati: RiccatiGain = riccati_gain(mission.vehicle.drag_per_mass_1_s, fg.zeta, fg.iota)
        self.alpha = initial_alpha(fg, 1)
        self.beta = np.array([fg.beta0])
        self._last_t_s: float | None = None
        self._last_leader_vel: NDArray[np.float64] | None = None
        self._group_blocks: dict[tuple[str, ...], _Blocks] = {}  # see follower_commands
        hears_leader = fg.mode == "leader" or h.d[index] > 0
        self.neighbours = (*self._nbr_names, *((self._leader,) if hears_leader else ()))

    def command(self, t_s: float, own: Kinematics, nbrs: dict[str, NeighbourState]) -> AgentOutput:
        return follower_commands([self], t_s, {self.name: own}, {self.name: nbrs})[self.name]

    def _rows(self, own: Kinematics, nbrs: dict[str, NeighbourState]) -> tuple[list[F64], F64]:
        """This follower's star-graph rows (itself, then each neighbour) and its leader's velocity."""
        if _fresh(nbrs, self._leader) or (self._last_leader_vel is None and self._leader in nbrs):
            self._last_leader_vel = nbrs[self._leader].vel_m_s
        leader_vel = own.vel_m_s if self._last_leader_vel is None else self._last_leader_vel
        rows = [own.vel_m_s, *(nbrs[n].vel_m_s if _fresh(nbrs, n) else own.vel_m_s for n in self._nbr_names)]
        return rows, leader_vel

    def _step_s(self, t_s: float) -> float:
        """The time since this follower's last tick: α_f and β_f take a forward Euler step of it
        (they move slowly next to the 50 Hz control rate)."""
        dt = 0.0 if self._last_t_s is None else t_s - self._last_t_s
        self._last_t_s = t_s
        return dt


@dataclass(frozen=True)
class _Blocks:
    """Followers' star graphs side by side: one graph whose rows are every follower's rows."""

    first_row: tuple[int, ...]  # per follower, the row of the follower itself
    edges: EdgeList
    d: F64


def _blocks(followers: tuple[FollowerAgent, ...]) -> _Blocks:
    first, edges = _side_by_side([f._edges for f in followers])
    d = np.concatenate([[float(f._d[0])] + [0.0] * len(f._nbr_names) for f in followers])
    return _Blocks(first, edges, d)


def follower_commands(
    followers: list[FollowerAgent], t_s: float, own: dict[str, Kinematics],
    seen: dict[str, dict[str, NeighbourState]],
) -> dict[str, AgentOutput]:  # fmt: skip
    """Every given follower's command from one call of law (4.3)–(4.5).

    Each follower's star graph (its own row, then a row per neighbour) is laid side by side
    with the others', so one vectorised call computes exactly what each would alone; a
    100-follower tick costs one law call instead of a hundred.
    """
    if not followers:
        return {}
    blocks = _cached_blocks(followers, _blocks)
    n_rows = blocks.edges.n_nodes
    vel, leader_vel = np.empty((n_rows, 3)), np.empty((n_rows, 3))
    alpha = np.zeros((n_rows, 3, 3))
    beta = np.ones(n_rows)
    for f, first in zip(followers, blocks.first_row, strict=True):
        rows, lv = f._rows(own[f.name], seen[f.name])
        vel[first : first + len(rows)] = rows
        leader_vel[first : first + len(rows)] = lv
        alpha[first] = f.alpha[0]
        beta[first] = f.beta[0]
    first_agent = followers[0]
    cmd = follower_adaptive_law(vel, leader_vel, blocks.edges, blocks.d, alpha, beta,
                                first_agent._riccati, first_agent._gains)  # fmt: skip
    return _advance_all(followers, t_s, cmd, blocks, alpha, beta)


def _advance_all(
    followers: list[FollowerAgent], t_s: float, cmd: FollowerCommand, blocks: _Blocks, alpha: F64, beta: F64
) -> dict[str, AgentOutput]:
    """Every follower's output and α_f, β_f step, each array op once for the whole group."""
    rows = np.asarray(blocks.first_row)
    dt = np.array([f._step_s(t_s) for f in followers])
    alpha_now, beta_now = alpha[rows], beta[rows]
    alpha_next = alpha_now + dt[:, None, None] * cmd.alpha_dot[rows]
    beta_next = beta_now + dt * cmd.beta_dot[rows]
    u_raw = cmd.u_m_s2[rows]
    saturated = (np.abs(u_raw) > followers[0]._gains.upsilon).any(axis=1).tolist()
    eta, e_fl, u_sat = cmd.eta_m_s[rows], cmd.e_fl_m_s[rows], cmd.u_sat_m_s2[rows]
    out = {}
    for k, f in enumerate(followers):
        internals = {"alpha": alpha_now[k], "beta": float(beta_now[k]), "eta_m_s": eta[k],
                     "e_fl_m_s": e_fl[k], "u_raw_m_s2": u_raw[k], "saturated": saturated[k]}  # fmt: skip
        f.alpha, f.beta = alpha_next[k : k + 1], beta_next[k : k + 1]
        out[f.name] = AgentOutput(u_sat[k], internals)
    return out


def agent_commands(
    agents: list[Any], t_s: float, own: dict[str, Kinematics], seen: dict[str, dict[str, NeighbourState]]
) -> dict[str, AgentOutput]:
    """Every given agent's command, in the given order: the leaders in one law call, the
    followers in another. The flight and its replay both compute through here."""
    leaders = [a for a in agents if isinstance(a, LeaderAgent)]
    followers = [a for a in agents if isinstance(a, FollowerAgent)]
    singles = [a for a in agents if not isinstance(a, LeaderAgent | FollowerAgent)]
    out = {a.name: a.command(t_s, own[a.name], seen[a.name]) for a in singles}
    out.update(leader_commands(leaders, t_s, own, seen))
    out.update(follower_commands(followers, t_s, own, seen))
    return {a.name: out[a.name] for a in agents}


def build_agents(mission: Mission, hierarchy: Hierarchy, law: LeaderLaw) -> dict[str, Any]:
    """All agents of the mission, keyed by name, in fleet order."""
    agents: dict[str, Any] = {mission.exogenous.name: ExogenousLeaderAgent(mission)}
    for i, name in enumerate(hierarchy.leader_names):
        agents[name] = LeaderAgent(mission, hierarchy, i, law)
    for i, name in enumerate(hierarchy.follower_names):
        agents[name] = FollowerAgent(mission, hierarchy, i)
    return agents
