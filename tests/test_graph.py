"""Topology construction, quantities and validation."""

import networkx as nx
import numpy as np
import pytest

from quadform_env.control.graph import Topology


def test_paper_topology():
    t = Topology.paper()
    assert t.num_followers == 6 and not t.directed
    np.testing.assert_array_equal(t.leader_access, [1, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(t.normaliser, [3, 2, 2, 3, 2, 2])
    L = t.laplacian().toarray()
    np.testing.assert_allclose(L.sum(axis=1), 0.0)
    np.testing.assert_allclose(L, L.T)
    assert t.neighbours(0).tolist() == [1, 5]
    assert t.neighbours(3).tolist() == [2, 4]
    # (L + H) 1 = H_a, the identity the paper's proof uses after eq. (16)
    np.testing.assert_allclose(t.grounded_laplacian() @ np.ones(6), t.leader_access)


@pytest.mark.parametrize(
    "name, edges",
    [("ring", 5), ("path", 4), ("star", 4), ("complete", 10), ("directed_path", 4)],
)
def test_named_constructors(name, edges):
    t = Topology.named(name, 5)
    count = t.adjacency.nnz if t.directed else t.adjacency.nnz // 2
    assert count == edges
    assert t.unreachable_followers().size == 0


def test_neighbour_tables_are_padded_with_zero_weight():
    t = Topology.star(4)
    assert t.max_degree == 3
    assert t.neighbour_index.shape == (4, 3)
    np.testing.assert_array_equal(t.neighbour_weight.sum(axis=1), t.degree)
    # padding slots point at the follower itself
    assert t.neighbour_index[1].tolist() == [0, 1, 1]
    np.testing.assert_array_equal(t.neighbour_weight[1], [1, 0, 0])


def test_random_connected_is_connected_and_seeded():
    for seed in range(20):
        t = Topology.random_connected(9, edge_probability=0.1, num_informed=2, seed=seed)
        assert t.unreachable_followers().size == 0
        assert np.count_nonzero(t.leader_access) == 2
    a, b = Topology.random_connected(9, seed=3), Topology.random_connected(9, seed=3)
    assert a == b


def test_random_geometric_scales_and_is_connected():
    t = Topology.random_geometric(10_000, mean_degree=6.0, seed=1)
    assert t.num_followers == 10_000
    assert 4.0 < t.degree.mean() < 8.0
    assert t.unreachable_followers().size == 0


def test_networkx_and_dense_inputs_agree():
    dense = nx.to_numpy_array(nx.cycle_graph(5))
    a = Topology(nx.cycle_graph(5), [1, 0, 0, 0, 0])
    b = Topology(dense, [1, 0, 0, 0, 0])
    assert a == b == Topology.ring(5)


def test_weighted_graph():
    A = np.array([[0, 2.0], [2.0, 0]])
    t = Topology(A, [0.5, 0.0])
    np.testing.assert_allclose(t.normaliser, [2.5, 2.0])


@pytest.mark.parametrize(
    "adjacency, access, message",
    [
        (np.zeros((2, 3)), [1, 0], "square"),
        (np.zeros((3,)), [1, 0, 0], "square"),
        ([[0, 1], [1, 0]], [1, 0, 0], r"leader_access must have shape \(2,\)"),
        ([[0, -1], [-1, 0]], [1, 0], "negative"),
        ([[1, 1], [1, 0]], [1, 0], "self-loops at followers \\[0\\]"),
        ([[0, np.nan], [np.nan, 0]], [1, 0], "finite"),
        ([[0, 1], [1, 0]], [-1, 0], "leader_access"),
        ([[0, 1], [1, 0]], [0, 0], r"followers \[0, 1\] cannot receive"),
    ],
)
def test_invalid_topologies(adjacency, access, message):
    with pytest.raises(ValueError, match=message):
        Topology(adjacency, access)


def test_disconnected_component_without_leader_is_named():
    with pytest.raises(ValueError, match=r"followers \[3, 4, 5\].*connected component"):
        Topology.from_edges(6, [(0, 1), (1, 2), (3, 4), (4, 5)], informed=(0,))
    # the same graph is admissible once a follower of the second component hears the leader
    Topology.from_edges(6, [(0, 1), (1, 2), (3, 4), (4, 5)], informed=(0, 4))


def test_directed_graph_needs_spanning_tree_from_leader():
    # 2 listens to 1, 1 listens to 0; the leader is heard by 2 only: 0 and 1 are cut off
    with pytest.raises(ValueError, match=r"followers \[0, 1\].*spanning tree"):
        Topology.from_edges(3, [(1, 0), (2, 1)], informed=(2,), directed=True)
    t = Topology.from_edges(3, [(1, 0), (2, 1)], informed=(0,), directed=True)
    assert t.directed


def test_bad_names_and_counts():
    with pytest.raises(ValueError, match="unknown topology 'torus'"):
        Topology.named("torus", 4)
    with pytest.raises(ValueError, match="num_followers"):
        Topology.ring(0)
    with pytest.raises(ValueError, match="informed followers"):
        Topology.ring(4, informed=(7,))
    with pytest.raises(ValueError, match="6 followers"):
        Topology.named("paper", 5)
    with pytest.raises(IndexError):
        Topology.paper().neighbours(6)
