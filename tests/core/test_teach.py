"""The Graph lab's core: the paper graph's rounds against a hand-worked table, and the slice graph against scipy and
the 3-D solver on the restricted problem."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.solver.paths import shortest_optical_paths
from sss_core.teach import dijkstra_order, paper_graph, relaxation_rounds, slice_graph
from sss_core.teach.graphs import busiest_layer, check_axis, scene_slice_graph

INF = math.inf
#: The paper graph worked by hand. Edges: A-B 2, B-D 1, D-C 2, C-E 1, A-C 6, A-E 9, B-E 6, E-F 1; seed A = 0.
#: Each round, every node written in the round before offers n + d to its neighbours; each takes the smallest
#: offer that beats what it holds.
#:   round 1: A(0) offers B 2, C 6, E 9.
#:   round 2: B(2) offers D 3, E 8; C(6) offers D 8, E 7, A 6; E(9) offers F 10, C 10, B 15 -> D 3, E 7, F 10.
#:   round 3: D(3) offers C 5, B 4; E(7) offers F 8, C 8; F(10) offers E 11 -> C 5, F 8.
#:   round 4: C(5) offers E 6, D 7, A 11; F(8) offers E 9 -> E 6.
#:   round 5: E(6) offers F 7, C 7, B 12, A 15 -> F 7.
#:   round 6: F(7) offers E 8: nothing is written.
HAND_ROUNDS = [
    #  A    B    C    D    E    F
    [0.0, INF, INF, INF, INF, INF],
    [0.0, 2.0, 6.0, INF, 9.0, INF],
    [0.0, 2.0, 6.0, 3.0, 7.0, 10.0],
    [0.0, 2.0, 5.0, 3.0, 7.0, 8.0],
    [0.0, 2.0, 5.0, 3.0, 6.0, 8.0],
    [0.0, 2.0, 5.0, 3.0, 6.0, 7.0],
    [0.0, 2.0, 5.0, 3.0, 6.0, 7.0],
]
HAND_WRITTEN = [["A"], ["B", "C", "E"], ["D", "E", "F"], ["C", "F"], ["E"], ["F"], []]
#: Dijkstra by hand: settle A (writes B 2, C 6, E 9), B (D 3, E 8), D (C 5), C (E 6), E (F 7), F (nothing).
HAND_DIJKSTRA_ORDER = ["A", "B", "D", "C", "E", "F"]
HAND_DIJKSTRA_WRITES = [1, 3, 2, 1, 1, 1, 0]


def test_the_rounds_on_the_paper_graph_follow_the_hand_worked_table():
    graph = paper_graph()
    rounds = relaxation_rounds(graph)
    assert len(rounds) == len(HAND_ROUNDS)
    for k, expected in enumerate(HAND_ROUNDS):
        assert rounds.values_after(k).tolist() == expected, f"round {k}"
    assert [[graph.names[n] for n in step.written] for step in rounds.steps] == HAND_WRITTEN
    assert [step.writes for step in rounds.steps] == [len(w) for w in HAND_WRITTEN]
    assert rounds.writes == 11
    # The edge that improved E in round 4 is C-E.
    step = rounds.steps[4]
    edge = int(step.edges[list(step.written).index(graph.node_named("E"))])
    assert {graph.names[graph.edge_from[edge]], graph.names[graph.edge_to[edge]]} == {"C", "E"}


def test_dijkstra_order_on_the_paper_graph_settles_one_node_per_step_and_writes_less():
    graph = paper_graph()
    rounds, order = relaxation_rounds(graph), dijkstra_order(graph)
    assert [graph.names[n] for n in order.settle_order] == HAND_DIJKSTRA_ORDER
    assert [step.writes for step in order.steps] == HAND_DIJKSTRA_WRITES
    assert order.writes == 9 < rounds.writes
    assert order.relaxations == 2 * graph.n_edges < rounds.relaxations  # each edge from each side once
    assert order.final_values.tolist() == HAND_ROUNDS[-1]
    # Settled values are never written again.
    for k, node in enumerate(order.settle_order, start=1):
        assert all(node not in step.written for step in order.steps[k:])


def test_the_shortest_path_from_a_to_e_is_a_b_d_c_e():
    graph = paper_graph()
    for trace in (relaxation_rounds(graph), dijkstra_order(graph)):
        assert [graph.names[n] for n in trace.path_to_seed(graph.node_named("E"))[::-1]] == ["A", "B", "D", "C", "E"]
        assert trace.path_to_seed(graph.node_named("A")) == [graph.node_named("A")]


def test_every_step_has_a_sentence_that_names_its_writes():
    graph = paper_graph()
    rounds, order = relaxation_rounds(graph), dijkstra_order(graph)
    assert rounds.steps[1].sentence.startswith("Round 1:") and "B ∞ → 2" in rounds.steps[1].sentence
    assert "nothing is written" in rounds.steps[-1].sentence and "11 writes" in rounds.steps[-1].sentence
    assert order.steps[3].sentence.startswith("Step 3: D") and "C 6 → 5" in order.steps[3].sentence
    assert "every node is settled" in order.steps[-1].sentence
    assert len({step.sentence for step in rounds.steps + order.steps}) == len(rounds) + len(order)


def _oracle(graph) -> np.ndarray:
    """scipy's dijkstra on the same 2-D graph, with a super-source joined to every seed."""
    n = graph.n_nodes
    offset = 1.0  # scipy drops explicit zeros
    rows = np.concatenate([graph.edge_from, graph.edge_to, np.full(len(graph.seed_nodes), n)])
    cols = np.concatenate([graph.edge_to, graph.edge_from, graph.seed_nodes])
    weights = np.concatenate([graph.edge_cost, graph.edge_cost, graph.seed_values + offset])
    matrix = scipy.sparse.csr_matrix((weights, (rows, cols)), shape=(n + 1, n + 1))
    return dijkstra(matrix, indices=n)[:-1] - offset


def _restricted_solve(result, graph) -> np.ndarray:
    """The 3-D solver on the scene's grid with every voxel outside the slice emptied: D at the slice's nodes."""
    where = graph.slice
    keep = np.zeros(result.grid.shape, dtype=bool)
    index = [slice(None)] * 3
    index[where.axis] = where.index
    keep[tuple(index)] = True
    occupancy = result.grid.occupancy & keep
    seeds = result.seeds.voxel_index[keep.reshape(-1)[result.seeds.voxel_index]]
    depth = result.seeds.initial_depth[keep.reshape(-1)[result.seeds.voxel_index]]
    paths = shortest_optical_paths(occupancy, result.kappa[..., where.channel:where.channel + 1],
                                   result.grid.voxel_size, seeds, depth, neighbourhood=where.neighbourhood)
    return paths.depth_by_channel[0].reshape(-1)[where.voxel_index]


@pytest.fixture(scope="module")
def veined_result():
    """A heterogeneous material (κ varies between neighbours) with the 98-neighbour stencil, whose long in-plane
    edges need their crossed voxels occupied."""
    return Pipeline().update(SceneSettings(model="torus", resolution=20, material="veined:marble+ketchup,scale=4",
                                           neighbourhood=98, shadow_map_resolution=128))


@pytest.mark.parametrize(("axis", "index", "channel"), [("z", None, 0), ("x", 14, 2), ("y", None, 1)])
def test_the_slice_graph_ends_where_scipy_and_the_3d_solver_on_the_restricted_problem_end(
        bunny_result, axis, index, channel):
    graph = scene_slice_graph(bunny_result, axis=axis, index=index, channel=channel)
    assert graph.slice.axis == check_axis(axis) and graph.n_nodes > 50 and len(graph.seed_nodes) > 0
    if index is not None:
        assert graph.slice.index == index
    rounds, order = relaxation_rounds(graph), dijkstra_order(graph)
    oracle = _oracle(graph)
    assert np.isfinite(oracle).any()
    np.testing.assert_allclose(rounds.final_values, oracle, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(order.final_values, oracle, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rounds.final_values, _restricted_solve(bunny_result, graph), rtol=1e-9, atol=1e-12)
    assert order.expansions == graph.n_nodes <= rounds.expansions
    assert order.relaxations <= rounds.relaxations


def test_dijkstra_can_write_more_than_the_rounds_while_sending_on_less():
    """Three seeds offer a node 10, 9 and 7: Dijkstra settles them in order of their values and lowers the node each
    time (3 writes); one round takes the smallest offer (1 write). Dijkstra still sends each value on only once."""
    from sss_core.teach import TeachGraph

    graph = TeachGraph(kind="paper", names=("S1", "S2", "S3", "V", "W"), positions=np.zeros((5, 2)),
                       edge_from=np.array([0, 1, 2, 3]), edge_to=np.array([3, 3, 3, 4]),
                       edge_cost=np.array([10.0, 8.0, 5.0, 1.0]), seed_nodes=np.array([0, 1, 2]),
                       seed_values=np.array([0.0, 1.0, 2.0]))
    rounds, order = relaxation_rounds(graph), dijkstra_order(graph)
    assert rounds.final_values.tolist() == order.final_values.tolist() == [0.0, 1.0, 2.0, 7.0, 8.0]
    assert (order.writes, rounds.writes) == (3 + 3 + 1, 3 + 1 + 1)
    assert (order.expansions, rounds.expansions) == (5, 5)
    assert [graph.names[n] for n in order.path_to_seed(4)] == ["W", "V", "S3"]


def test_the_slice_graph_of_a_heterogeneous_98_stencil_scene_matches_the_3d_solver(veined_result):
    graph = scene_slice_graph(veined_result, axis="z")
    kappa = veined_result.kappa[..., 0].reshape(-1)[graph.slice.voxel_index]
    assert kappa.max() > 1.5 * kappa.min()  # the veins are in the slice
    lengths = graph.edge_cost / ((kappa[graph.edge_from] + kappa[graph.edge_to]) / 2 * graph.slice.voxel_size)
    assert np.isclose(lengths, np.sqrt(5)).any()  # a (2, 1) edge of the 98 stencil
    rounds = relaxation_rounds(graph)
    np.testing.assert_allclose(rounds.final_values, _restricted_solve(veined_result, graph), rtol=1e-9, atol=1e-12)
    assert dijkstra_order(graph).relaxations <= rounds.relaxations


def test_a_slice_path_runs_along_edges_back_to_a_seed(bunny_result):
    graph = scene_slice_graph(bunny_result, axis="z")
    rounds = relaxation_rounds(graph)
    values = rounds.final_values
    far = int(np.argmax(np.where(np.isfinite(values), values, -1)))
    path = rounds.path_to_seed(far)
    assert len(path) > 2 and path[-1] in graph.seed_nodes.tolist()
    cost = {frozenset(pair): c for pair, c in zip(zip(graph.edge_from.tolist(), graph.edge_to.tolist(), strict=True),
                                                   graph.edge_cost.tolist(), strict=True)}
    seed_value = graph.seed_values[graph.seed_nodes.tolist().index(path[-1])]
    total = seed_value + sum(cost[frozenset(pair)] for pair in zip(path[:-1], path[1:], strict=True))
    assert total == pytest.approx(values[far], rel=1e-12)


def test_the_default_slice_is_a_middle_layer_with_the_most_seeds(bunny_result):
    graph = scene_slice_graph(bunny_result, axis="z")
    layers = np.unravel_index(bunny_result.seeds.voxel_index, bunny_result.grid.shape)[2]
    filled = np.flatnonzero(bunny_result.grid.occupancy.any(axis=(0, 1)))
    low, high = filled.min(), filled.max()
    middle = [k for k in range(bunny_result.grid.shape[2]) if abs(k - (low + high) / 2) <= (high - low) / 4]
    counts = {k: int(np.sum(layers == k)) for k in middle}
    assert graph.slice.index in middle and counts[graph.slice.index] == max(counts.values())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"axis": "w"}, "axis must be x, y or z; got 'w'"),
        ({"axis": 3}, "axis must be x, y or z"),
        ({"index": 40}, r"from 0 to \d+ along z; got 40"),
        ({"index": -1}, "got -1"),
        ({"index": 0}, "Layer 0 across z has no object voxel"),
        ({"channel": 3}, "Channel 3 does not exist"),
    ],
)
def test_a_bad_slice_is_one_sentence(bunny_result, change, message):
    with pytest.raises(SSSInputError, match=message):
        scene_slice_graph(bunny_result, **({"axis": "z"} | change))


def test_a_layer_without_seeds_and_a_scene_without_seeds_are_refused(bunny_result):
    grid = bunny_result.grid
    layers = np.unravel_index(bunny_result.seeds.voxel_index, grid.shape)[0]
    dark = [k for k in range(grid.shape[0]) if grid.occupancy[k].any() and not np.any(layers == k)]
    assert dark, "the bunny lit from the left should have unlit layers across x"
    arrays = (grid.occupancy, bunny_result.kappa, grid.voxel_size)
    with pytest.raises(SSSInputError, match=f"Layer {dark[0]} across x has no seed"):
        slice_graph(*arrays, bunny_result.seeds.voxel_index, bunny_result.seeds.initial_depth, axis="x",
                    index=dark[0])
    with pytest.raises(SSSInputError, match="no seeds"):
        slice_graph(*arrays, np.zeros(0, dtype=np.int64), np.zeros(0), axis="x")
    with pytest.raises(SSSInputError, match="no seeds"):
        busiest_layer(grid.occupancy, np.zeros(0, dtype=np.int64), 0)


def test_a_node_name_that_is_not_in_the_graph_is_one_sentence():
    with pytest.raises(SSSInputError, match="no node named 'G'; its nodes are A, B, C, D, E, F"):
        paper_graph().node_named("G")
    with pytest.raises(SSSInputError, match="Node 6 is not in the graph"):
        relaxation_rounds(paper_graph()).path_to_seed(6)
