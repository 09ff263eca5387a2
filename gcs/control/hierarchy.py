"""The mission's graphs as arrays: who listens to whom, checked against Assumption 2.1."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.control.graph import EdgeList, augmented_laplacian, check_nonsingular_m_matrix
from gcs.mission.model import Mission


@dataclass(frozen=True)
class Hierarchy:
    leader_names: tuple[str, ...]
    follower_names: tuple[str, ...]
    leader_edges: EdgeList  # among leaders, a_ij
    b: NDArray[np.float64]  # (M,) links from l0
    offsets_m: NDArray[np.float64]  # (M, 3) Δ_i
    follower_edges: EdgeList  # among followers of the same cluster, a_fj
    d: NDArray[np.float64]  # (N,) links from the cluster leader
    leader_of_follower: NDArray[np.int64]  # (N,) index into leader_names
    slot_offsets_m: NDArray[np.float64]  # (N, 3)

    @property
    def formation_center_m(self) -> NDArray[np.float64]:
        """mean(Δ): the formation's centre, which (2.3) places on l0."""
        return self.offsets_m.mean(axis=0)


def build_hierarchy(mission: Mission) -> Hierarchy:
    leaders = tuple(l.name for l in mission.leaders)
    followers = tuple(f.name for f in mission.followers)
    li = {n: i for i, n in enumerate(leaders)}
    fi = {n: i for i, n in enumerate(followers)}

    leader_edges = EdgeList.undirected(
        len(leaders), [(li[e.a], li[e.b], e.weight) for e in mission.leader_edges]
    )
    b = np.array([l.b for l in mission.leaders])
    check_nonsingular_m_matrix(augmented_laplacian(leader_edges, b), "leader graph (L + B)", leaders)

    pairs = []
    for cluster in mission.clusters:
        local = EdgeList.undirected(
            len(cluster.followers),
            [(_index(cluster, e.a), _index(cluster, e.b), e.weight) for e in cluster.edges],
        )
        d_local = np.array([f.d for f in cluster.followers])
        members = [f.name for f in cluster.followers]
        what = f"cluster of leader {cluster.leader}"
        check_nonsingular_m_matrix(augmented_laplacian(local, d_local), what, members)
        pairs += [(fi[e.a], fi[e.b], e.weight) for e in cluster.edges]

    return Hierarchy(
        leader_names=leaders,
        follower_names=followers,
        leader_edges=leader_edges,
        b=b,
        offsets_m=np.array([l.offset_m for l in mission.leaders]),
        follower_edges=EdgeList.undirected(len(followers), pairs),
        d=np.array([f.d for f in mission.followers]),
        leader_of_follower=np.array([li[mission.leader_of(f)] for f in followers], dtype=np.int64),
        slot_offsets_m=np.array([f.slot_offset_m for f in mission.followers]).reshape(-1, 3),
    )


def _index(cluster, name: str) -> int:  # type: ignore[no-untyped-def]
    return [f.name for f in cluster.followers].index(name)
