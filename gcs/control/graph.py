"""Communication graphs of the hierarchy: Laplacians, augmented Laplacians, Lemma 2.2 weights.

A graph is held as an edge list (both directions of every undirected edge) so that the laws
can sum over neighbours with one `np.bincount` per axis, however many agents there are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse
from numpy.typing import NDArray

# Below this many nodes a dense summation matrix beats sparse bookkeeping overhead.
_DENSE_MAX_NODES = 64


class GraphError(ValueError):
    """A communication graph that violates Assumption 2.1."""


@dataclass(frozen=True)
class EdgeList:
    """Directed edges i ← j with weight a_ij; an undirected edge appears once each way."""

    n_nodes: int
    receiver: NDArray[np.int64]
    sender: NDArray[np.int64]
    weight: NDArray[np.float64]
    _summation: object = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        shape = (self.n_nodes, len(self.receiver))
        summation = scipy.sparse.csr_matrix(
            (self.weight, (self.receiver, np.arange(len(self.receiver)))), shape=shape
        )
        dense = self.n_nodes <= _DENSE_MAX_NODES
        object.__setattr__(self, "_summation", summation.toarray() if dense else summation)

    @staticmethod
    def undirected(n_nodes: int, pairs: Sequence[tuple[int, int, float]]) -> EdgeList:
        recv = [i for i, j, _ in pairs] + [j for i, j, _ in pairs]
        send = [j for i, j, _ in pairs] + [i for i, j, _ in pairs]
        weights = [w for *_, w in pairs] * 2
        return EdgeList(
            n_nodes,
            np.asarray(recv, dtype=np.int64),
            np.asarray(send, dtype=np.int64),
            np.asarray(weights, dtype=np.float64),
        )

    def adjacency(self) -> NDArray[np.float64]:
        a = np.zeros((self.n_nodes, self.n_nodes))
        np.add.at(a, (self.receiver, self.sender), self.weight)
        return a

    def degree(self) -> NDArray[np.float64]:
        return np.bincount(self.receiver, weights=self.weight, minlength=self.n_nodes)

    def neighbour_sum(self, per_edge: NDArray[np.float64]) -> NDArray[np.float64]:
        """Σ_j a_ij x_ij for per-edge rows x (n_edges, k) → per-node rows (n_nodes, k)."""
        return np.asarray(self._summation @ per_edge)


def laplacian(edges: EdgeList) -> NDArray[np.float64]:
    a = edges.adjacency()
    return np.diag(a.sum(axis=1)) - a


def augmented_laplacian(edges: EdgeList, pinning: NDArray[np.float64]) -> NDArray[np.float64]:
    """L̄ = L + B, with B = diag(b_i) (leaders) or diag(d_fl) (a cluster's followers)."""
    return laplacian(edges) + np.diag(np.asarray(pinning, dtype=np.float64))


def check_nonsingular_m_matrix(
    matrix: NDArray[np.float64], what: str, names: Sequence[str] | None = None
) -> None:
    """Assumption 2.1: L̄ must be a non-singular M-matrix; raise naming `what` (and, given the
    nodes' `names`, the agents with no path to the leader) if it is not.

    L̄ has non-positive off-diagonals by construction, so it is a non-singular M-matrix exactly
    when all its eigenvalues have positive real part: the graph is connected and at least one
    node is pinned to its leader.
    """
    off = matrix - np.diag(np.diag(matrix))
    if np.any(off > 0):
        raise GraphError(f"{what}: augmented Laplacian has positive off-diagonal entries")
    eig = np.linalg.eigvals(matrix)
    if matrix.size and np.min(eig.real) <= 1e-9:
        smallest = float(np.min(eig.real)) if np.min(eig.real) < -1e-9 else 0.0  # not "-3e-17"
        cut_off = [names[i] for i in cut_off_nodes(matrix)] if names is not None else []
        who = f"{', '.join(cut_off)} {'has' if len(cut_off) == 1 else 'have'} none; " if cut_off else ""
        raise GraphError(
            f"{what}: augmented Laplacian is not a non-singular M-matrix (smallest eigenvalue "
            f"{smallest:.3g}): every agent needs a path to its leader ({who}"
            "the graph must be connected and at least one agent must hear the leader)"
        )


def cut_off_nodes(matrix: NDArray[np.float64]) -> list[int]:
    """The nodes of L̄ = L + B with no path to a pinned node: L's rows sum to 0, so a row of L̄
    sums to that node's pinning b_i, and its off-diagonal entries are its edges."""
    reached = set(np.flatnonzero(matrix.sum(axis=1) > 1e-12).tolist())
    frontier = list(reached)
    while frontier:
        node = frontier.pop()
        for other in np.flatnonzero(matrix[:, node] < 0).tolist():
            if other not in reached:
                reached.add(other)
                frontier.append(other)
    return [i for i in range(matrix.shape[0]) if i not in reached]


def lemma22_weights(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lemma 2.2: w = (L̄ᵀ)⁻¹ 1, positive for a non-singular M-matrix."""
    return np.linalg.solve(matrix.T, np.ones(matrix.shape[0]))
