import numpy as np
import pytest

from gcs.control.graph import (
    EdgeList,
    GraphError,
    augmented_laplacian,
    check_nonsingular_m_matrix,
    cut_off_nodes,
    laplacian,
    lemma22_weights,
)


def path(n):
    return EdgeList.undirected(n, [(i, i + 1, 1.0) for i in range(n - 1)])


def test_laplacian_of_paper_leader_graph():
    lap = laplacian(path(3))
    assert np.array_equal(lap, [[1, -1, 0], [-1, 2, -1], [0, -1, 1]])
    assert np.allclose(lap.sum(axis=1), 0)


def test_pinned_path_is_nonsingular_m_matrix_with_positive_weights():
    lbar = augmented_laplacian(path(3), np.array([1.0, 0, 0]))
    check_nonsingular_m_matrix(lbar, "leaders")
    w = lemma22_weights(lbar)
    assert np.all(w > 0)
    # Lemma 2.2: W L̄ + L̄ᵀ W is positive definite.
    sym = np.diag(w) @ lbar + lbar.T @ np.diag(w)
    assert np.min(np.linalg.eigvalsh(sym)) > 0


def test_disconnected_graph_is_rejected_by_name():
    edges = EdgeList.undirected(3, [(0, 1, 1.0)])  # node 2 alone
    with pytest.raises(GraphError, match="cluster of leader l9"):
        check_nonsingular_m_matrix(augmented_laplacian(edges, np.array([1.0, 0, 0])), "cluster of leader l9")
    with pytest.raises(GraphError, match=r"smallest eigenvalue 0\): .*\(f3 has none;"):
        lbar = augmented_laplacian(edges, np.array([1.0, 0, 0]))
        check_nonsingular_m_matrix(lbar, "cluster of leader l9", ["f1", "f2", "f3"])


def test_cut_off_nodes_are_those_without_a_path_to_a_pinned_one():
    edges = EdgeList.undirected(5, [(0, 1, 1.0), (1, 2, 0.5), (3, 4, 2.0)])
    assert cut_off_nodes(augmented_laplacian(edges, np.array([0, 0, 1.0, 0, 0]))) == [3, 4]
    assert cut_off_nodes(augmented_laplacian(edges, np.array([0, 0, 1.0, 0, 1.0]))) == []


def test_unpinned_graph_is_rejected():
    with pytest.raises(GraphError, match="hear the leader"):
        check_nonsingular_m_matrix(augmented_laplacian(path(3), np.zeros(3)), "leaders")


@pytest.mark.parametrize("n", [5, 200])  # dense and sparse summation paths
def test_neighbour_sum_matches_adjacency(n):
    rng = np.random.default_rng(1)
    edges = EdgeList.undirected(n, [(i, i + 1, float(rng.uniform(0.5, 2))) for i in range(n - 1)])
    x = rng.normal(size=(n, 3))
    per_edge = x[edges.receiver] - x[edges.sender]
    assert np.allclose(edges.neighbour_sum(per_edge), laplacian(edges) @ x)
