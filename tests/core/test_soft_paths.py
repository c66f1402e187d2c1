"""The ``soft`` model (:mod:`sss_core.solver.soft`) against exact answers.

T → 0 against the exact solver, a small graph against a brute-force sum over
its walks, T = 1 against two closed forms of the absorbing random walk, the
path density at T → 0 against the solver's traced path, and every T against a
direct sparse solve of the unscaled system.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from sss_core.errors import SSSInputError
from sss_core.solver import soft as soft_paths
from sss_core.solver import soft_voxels
from sss_core.solver.paths import shortest_optical_paths, trace_path
from sss_core.solver.soft import check_temperature, exact_tree, graph_from_edges, soft_node_values, soft_path_use
from sss_core.solver.soft_voxels import path_density, soft_optical_depth, voxel_adjacency
from sss_core.teach.graphs import paper_graph


def _random_grid(seed: int, side: int = 9) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A blob with holes, κ varying tenfold per voxel and channel, three seeds with different starting values."""
    rng = np.random.default_rng(seed)
    occupancy = np.zeros((side + 2,) * 3, bool)
    occupancy[1:-1, 1:-1, 1:-1] = rng.random((side,) * 3) < 0.8
    kappa = rng.uniform(0.1, 1.0, (*occupancy.shape, 3))
    occupied = np.flatnonzero(occupancy)
    seeds = rng.choice(occupied, size=3, replace=False)
    depth = rng.uniform(0.0, 1.0, (3, 3))
    return occupancy, kappa, seeds, depth


def _dense_soft(graph, seeds: np.ndarray, values: np.ndarray, temperature: float, channel: int) -> np.ndarray:
    """D_T by a direct sparse solve of (I − W_Tᵀ) z = b, unscaled: the oracle where nothing underflows."""
    n = graph.n_nodes
    tail = graph.tail
    weights = np.exp(-graph.cost[channel] / temperature) / graph.degree[tail]
    w = scipy.sparse.csr_matrix((weights, (tail, graph.neighbour)), shape=(n, n))
    b = np.zeros(n)
    b[seeds] = np.exp(-values[:, channel] / temperature)
    z = scipy.sparse.linalg.spsolve((scipy.sparse.identity(n) - w.T).tocsc(), b)
    with np.errstate(divide="ignore"):
        return -temperature * np.log(z)


@pytest.mark.parametrize(("seed", "neighbourhood"), [(1, 6), (2, 26), (3, 98)])
def test_small_temperature_is_the_exact_solver(seed: int, neighbourhood: int) -> None:
    occupancy, kappa, seeds, depth = _random_grid(seed)
    paths = shortest_optical_paths(occupancy, kappa, 0.7, seeds, depth, neighbourhood=neighbourhood)
    adjacency = voxel_adjacency(occupancy, 0.7, neighbourhood=neighbourhood)
    exact = paths.depth_by_channel
    at_zero = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=0.0)
    np.testing.assert_array_equal(at_zero, exact)
    # A real solve: the rescaled system must keep every reached voxel finite and reach D as T → 0.
    tiny = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=1e-12)
    reached = np.isfinite(exact)
    assert np.array_equal(np.isfinite(tiny), reached)
    np.testing.assert_allclose(tiny[reached], exact[reached], rtol=0, atol=1e-9)
    # Far below the float64 range of exp(−D/T) (D/T ~ 1e5 at T = 1e-5), still within T·(ln-degree sum) of D.
    cold = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=1e-5)
    assert np.all(np.isfinite(cold[reached]))
    assert np.max(np.abs(cold[reached] - exact[reached])) < 1e-5 * 40 * np.log(neighbourhood)
    assert np.max(np.abs(cold[reached] - exact[reached])) > 0  # it did solve


@pytest.mark.parametrize("temperature", [0.05, 0.4, 1.0, 3.0])
def test_rescaled_solve_equals_a_direct_solve(temperature: float) -> None:
    occupancy, kappa, seeds, depth = _random_grid(7, side=7)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth)
    adjacency = voxel_adjacency(occupancy, 0.5)
    soft = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=temperature)
    graph = adjacency.graph(kappa)
    nodes = adjacency.node_of()[seeds]
    for channel in range(3):
        expected = _dense_soft(graph, nodes, depth, temperature, channel)
        got = soft[channel].reshape(-1)[adjacency.voxels]
        finite = np.isfinite(expected)
        assert np.array_equal(np.isfinite(got), finite)
        np.testing.assert_allclose(got[finite], expected[finite], rtol=0, atol=1e-9 * max(1.0, temperature))


def _brute_force(n: int, edges: list[tuple[int, int, float]], seeds: dict[int, float], temperature: float,
                 max_length: int) -> np.ndarray:
    """Σ over every walk of up to ``max_length`` steps from a seed, of P_ref · exp(−c / T), by enumeration."""
    neighbours: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for a, b, cost in edges:
        neighbours[a].append((b, cost))
        neighbours[b].append((a, cost))
    # Walks are enumerated one step at a time, each carrying its weight (no dynamic programming: every walk).
    total = np.zeros(n)
    walks = [(s, np.exp(-d / temperature)) for s, d in seeds.items()]
    for _ in range(max_length + 1):
        for node, weight in walks:
            total[node] += weight
        walks = [(other, weight * np.exp(-cost / temperature) / len(neighbours[node]))
                 for node, weight in walks for other, cost in neighbours[node]]
    return total


def test_small_graph_equals_the_sum_over_its_walks() -> None:
    # Five nodes: a square with a diagonal and a tail, two seeds.
    edges = [(0, 1, 1.0), (1, 2, 0.5), (2, 3, 1.5), (3, 0, 0.7), (0, 2, 2.0), (3, 4, 0.3)]
    seeds = {0: 0.0, 4: 1.0}
    temperature = 1.0
    graph, _ = graph_from_edges(5, np.array([a for a, _, _ in edges]), np.array([b for _, b, _ in edges]),
                                np.array([c for _, _, c in edges]))
    soft = soft_node_values(graph, np.array(list(seeds)), np.array(list(seeds.values())), temperature=temperature)[0]
    sums = [_brute_force(5, edges, seeds, temperature, length) for length in (4, 8, 12)]
    errors = [np.max(np.abs(-temperature * np.log(s) - soft)) for s in sums]
    assert errors[0] > errors[1] > errors[2]  # the enumeration converges towards the solve...
    assert errors[2] < 1e-3 and errors[0] > 1e-2  # ...and to it, from below (fewer walks, less light)
    assert np.all(-temperature * np.log(sums[2]) > soft)


def test_path_density_at_small_temperature_is_the_best_path() -> None:
    occupancy, kappa, seeds, depth = _random_grid(5)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth)
    adjacency = voxel_adjacency(occupancy, 0.5)
    reached = np.flatnonzero(np.isfinite(paths.depth_by_channel[1].reshape(-1)))
    picked = int(reached[np.argmax(paths.depth_by_channel[1].reshape(-1)[reached])])  # the farthest voxel
    best = trace_path(paths, picked, channel=1)
    assert len(best) > 5
    cold = path_density(adjacency, kappa, paths, seeds, depth, picked, temperature=1e-4)[1].reshape(-1)
    on_path = np.zeros(occupancy.size, bool)
    on_path[best] = True
    np.testing.assert_allclose(cold[on_path], 1.0, atol=1e-6)
    assert np.max(cold[~on_path]) < 1e-6
    assert abs(cold.sum() - len(best)) < 1e-4
    exact = path_density(adjacency, kappa, paths, seeds, depth, picked, temperature=0.0)[1].reshape(-1)
    np.testing.assert_array_equal(exact, on_path.astype(float))
    # Warmer, the paths spread out: less than all of them on the best path, more voxels crossed.
    warm = path_density(adjacency, kappa, paths, seeds, depth, picked, temperature=1.0)[1].reshape(-1)
    assert warm[picked] >= 1.0
    assert np.count_nonzero(warm > 1e-3) > 3 * len(best)
    assert np.all(warm[adjacency.occupancy.reshape(-1) == 0] == 0)


def test_path_use_matches_a_dense_forward_and_backward_solve() -> None:
    graph = paper_graph()
    soft, slot_edge = graph_from_edges(graph.n_nodes, graph.edge_from, graph.edge_to, graph.edge_cost)
    temperature, target = 2.0, graph.target
    use = soft_path_use(soft, graph.seed_nodes, graph.seed_values, target, temperature=temperature)
    n = graph.n_nodes
    w = np.zeros((n, n))
    w[soft.tail, soft.neighbour] = np.exp(-soft.cost[0] / temperature) / soft.degree[soft.tail]
    z = np.linalg.solve(np.eye(n) - w.T, np.eye(n)[0])  # seed A at 0
    y = np.linalg.solve(np.eye(n) - w, np.eye(n)[target])
    np.testing.assert_allclose(use.visits[0], z * y / z[target], rtol=1e-10)
    np.testing.assert_allclose(use.slot_use[0], z[soft.tail] * w[soft.tail, soft.neighbour] * y[soft.neighbour]
                               / z[target], rtol=1e-10)
    # Flow is kept: into every node but the seed, the expected uses that arrive are its visits
    # (the picked node's last visit ends the walk, the seed's first one starts it).
    arriving = np.bincount(soft.neighbour, weights=use.slot_use[0], minlength=n)
    np.testing.assert_allclose(arriving[1:], use.visits[0][1:], rtol=1e-10)
    assert len(slot_edge) == 2 * graph.n_edges


def test_paper_graph_table_at_one_temperature() -> None:
    """The paper graph at T = 1: the four simple routes to E by hand, then the table (4 decimals) and a dense solve.

    The walk leaves A for B, C or E with 1/3 each, B and C each have 3 neighbours, D 2. The routes to E:
    A→B→D→C→E costs 6 with P_ref = 1/3·1/3·1/2·1/3 = 1/54; A→C→E costs 7 with 1/9; A→B→E 8 with 1/9; A→E 9 with 1/3.
    Their terms sum to e^-6/54 + e^-7/9 + e^-8/9 + e^-9/3 = 2.2564e-4, −ln of it 8.3966; the walks that go back and
    forth add a little more light, so E's value is a little below. At T = 1 the best path is no longer the largest
    term: A→C→E brings twice its light.
    """
    graph = paper_graph()
    soft, _ = graph_from_edges(graph.n_nodes, graph.edge_from, graph.edge_to, graph.edge_cost)
    values = soft_node_values(soft, graph.seed_nodes, graph.seed_values, temperature=1.0)[0]
    routes = np.exp(-6) / 54 + np.exp(-7) / 9 + np.exp(-8) / 9 + np.exp(-9) / 3
    assert round(-np.log(routes), 4) == 8.3966
    assert -np.log(routes) - 0.1 < values[graph.target] < -np.log(routes)
    #           A         B        C        D        E         F
    expected = [-0.00209, 3.07348, 6.69457, 5.16230, 8.33777, 10.72406]
    np.testing.assert_allclose(values, expected, atol=1e-5)
    n = graph.n_nodes
    w = np.zeros((n, n))
    w[soft.tail, soft.neighbour] = np.exp(-soft.cost[0]) / soft.degree[soft.tail]
    dense = -np.log(np.linalg.solve(np.eye(n) - w.T, np.eye(n)[0]))
    np.testing.assert_allclose(values, dense, atol=1e-10)


def test_temperature_one_on_a_ring_is_the_random_walks_closed_form() -> None:
    """A ring of voxels (one wide, 6 neighbours: two each): the walk's Green's function on a cycle of length L.

    On the infinite chain z(k) = λ^|k| / sqrt(1 − a²), λ = (1 − sqrt(1 − a²)) / a, a = e^(−hκ) the survival per
    step; the cycle sums its images: z(k) = (λ^k + λ^(L−k)) / ((1 − λ^L) sqrt(1 − a²)).
    """
    side = 6
    occupancy = np.zeros((side + 2, side + 2, 3), bool)
    occupancy[1:-1, 1:-1, 1] = True
    occupancy[2:-2, 2:-2, 1] = False
    kappa = np.array([0.3, 0.6, 1.2])
    h = 0.8
    ring = [(1, y) for y in range(1, side + 1)] + [(x, side) for x in range(2, side + 1)] \
        + [(side, y) for y in range(side - 1, 0, -1)] + [(x, 1) for x in range(side - 1, 1, -1)]
    length = len(ring)
    assert length == 4 * (side - 1) == occupancy.sum()
    index = np.array([np.ravel_multi_index((x, y, 1), occupancy.shape) for x, y in ring])
    kappa_field = np.broadcast_to(kappa, (*occupancy.shape, 3))
    paths = shortest_optical_paths(occupancy, kappa_field, h, index[:1], np.zeros(1), neighbourhood=6)
    adjacency = voxel_adjacency(occupancy, h, neighbourhood=6)
    soft = soft_optical_depth(adjacency, kappa, paths, index[:1], np.zeros(1), temperature=1.0)
    k = np.arange(length)
    for channel, value in enumerate(kappa):
        a = np.exp(-h * value)
        root = np.sqrt(1 - a * a)
        lam = (1 - root) / a
        closed = (lam**k + lam ** (length - k)) / ((1 - lam**length) * root)
        np.testing.assert_allclose(soft[channel].reshape(-1)[index], -np.log(closed), atol=1e-10)


def test_temperature_one_on_a_block_is_the_walks_degree_measure() -> None:
    """Every voxel of a homogeneous block lit in proportion to its degree: z = E / (1 − a) exactly.

    For the reference walk, Σ_u deg(u) P(u, v) = deg(v) (its stationary measure); with every step surviving
    a = e^(−hκ) (6 neighbours, one edge length), b ∝ deg gives W_Tᵀ b = a b and z = Σ_n aⁿ b = b / (1 − a).
    """
    occupancy = np.zeros((7, 6, 5), bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    h, kappa = 0.5, np.array([0.4, 0.9, 2.0])
    adjacency = voxel_adjacency(occupancy, h, neighbourhood=6)
    degree = np.diff(adjacency.start)
    assert set(degree.tolist()) == {3, 4, 5, 6}
    depth = -np.log(degree / 6.0)
    kappa_field = np.broadcast_to(kappa, (*occupancy.shape, 3))
    paths = shortest_optical_paths(occupancy, kappa_field, h, adjacency.voxels, depth, neighbourhood=6)
    soft = soft_optical_depth(adjacency, kappa, paths, adjacency.voxels, depth, temperature=1.0)
    for channel, value in enumerate(kappa):
        a = np.exp(-h * value)
        np.testing.assert_allclose(soft[channel].reshape(-1)[adjacency.voxels], depth + np.log(1 - a), atol=1e-10)


def test_exact_tree_is_scipy_dijkstra_on_the_voxel_graph() -> None:
    occupancy, kappa, seeds, depth = _random_grid(11, side=6)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth, neighbourhood=18)
    adjacency = voxel_adjacency(occupancy, 0.5, neighbourhood=18)
    values, _ = exact_tree(adjacency.graph(kappa), adjacency.node_of()[seeds], depth)
    np.testing.assert_allclose(values, paths.depth_by_channel.reshape(3, -1)[:, adjacency.voxels], atol=1e-12)


@pytest.mark.parametrize("value", [-0.5, "warm", "0.25", float("nan"), float("inf"), 1e6, None, True])
def test_a_bad_temperature_is_refused_in_one_sentence(value: object) -> None:
    with pytest.raises(SSSInputError, match=r"^The temperature must be a number from 0 to 100 \(0 is the paper's "
                                            r"model\); got .*\.$"):
        check_temperature(value)
    assert check_temperature(np.float32(0.25)) == 0.25


def test_no_absorption_is_refused() -> None:
    occupancy = np.zeros((5, 3, 3), bool)
    occupancy[1:4, 1, 1] = True
    kappa = np.zeros((5, 3, 3, 1))
    paths = shortest_optical_paths(occupancy, kappa, 1.0, np.array([13]), np.zeros(1))
    with pytest.raises(SSSInputError, match="positive, finite attenuation"):
        soft_optical_depth(voxel_adjacency(occupancy, 1.0), kappa, paths, np.array([13]), np.zeros(1),
                           temperature=1.0)


def test_walks_enumeration_helper_counts_every_walk() -> None:
    # The oracle itself: on one edge of cost 0 at T = 1, the walks of up to 3 steps from 0 are 1 + 1 + 1 + 1 visits.
    total = _brute_force(2, [(0, 1, 0.0)], {0: 0.0}, 1.0, 3)
    assert total.tolist() == [2.0, 2.0]


def test_a_long_rod_at_a_high_temperature_equals_the_direct_solve() -> None:
    """On a rod the rescaled u grows about as 2^k (each step's 1/2 is in the scale), to e^50 and more: the solve
    still equals the direct one."""
    occupancy = np.zeros((124, 3, 3), bool)
    occupancy[1:-1, 1, 1] = True
    kappa = np.array([0.1])
    seed = np.array([np.ravel_multi_index((1, 1, 1), occupancy.shape)])
    paths = shortest_optical_paths(occupancy, np.broadcast_to(kappa, (*occupancy.shape, 1)), 1.0, seed, np.zeros(1),
                                   neighbourhood=6)
    adjacency = voxel_adjacency(occupancy, 1.0, neighbourhood=6)
    soft = soft_optical_depth(adjacency, kappa, paths, seed, np.zeros(1), temperature=50.0)[0].reshape(-1)
    graph = adjacency.graph(kappa)
    expected = _dense_soft(graph, adjacency.node_of()[seed], np.zeros((1, 1)), 50.0, 0)
    np.testing.assert_allclose(soft[adjacency.voxels], expected, rtol=0, atol=1e-9 * 50.0)
    graph_nodes, exact = soft_voxels._voxel_inputs(adjacency, paths, seed)
    solved = soft_paths._forward(graph, graph_nodes, np.zeros((1, 1)), 50.0, exact[0], exact[1], 1e-12)
    assert np.log(solved[0].u.max()) > 50


def test_a_start_at_a_nearby_temperature_gives_the_same_answer_in_fewer_sweeps() -> None:
    occupancy, kappa, seeds, depth = _random_grid(13, side=8)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth)
    adjacency = voxel_adjacency(occupancy, 0.5)
    near = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=0.9)
    cold = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=1.0)
    warm = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=1.0, guess=near)
    reached = np.isfinite(cold)
    assert np.array_equal(np.isfinite(warm), reached)
    np.testing.assert_allclose(warm[reached], cold[reached], rtol=0, atol=1e-9)
    graph = adjacency.graph(kappa)
    nodes, exact = soft_voxels._voxel_inputs(adjacency, paths, seeds)
    start = near.reshape(3, -1)[:, adjacency.voxels]
    sweeps = [[part.sweeps for part in soft_paths._forward(graph, nodes, depth, 1.0, exact[0], exact[1], 1e-12, g)]
              for g in (None, start)]
    # Chebyshev's acceleration leaves the start little to gain (its slowest error is not the one a change of T
    # makes): no channel takes more sweeps, and all of them together fewer.
    assert all(w <= c for c, w in zip(*sweeps, strict=True)) and sum(sweeps[1]) < sum(sweeps[0]), sweeps


@pytest.mark.parametrize("neighbourhood", [6, 26, 98])
def test_the_voxel_graph_is_symmetric_so_the_system_is_a_symmetric_m_matrix(neighbourhood: int) -> None:
    """The stencil and the crossed-voxel rule join u to w exactly when they join w to u, with the same cost: A = Aᵀ."""
    occupancy, kappa, _, _ = _random_grid(17, side=7)
    adjacency = voxel_adjacency(occupancy, 0.5, neighbourhood=neighbourhood)
    graph = adjacency.graph(kappa)
    n = graph.n_nodes
    for channel in range(3):
        a = scipy.sparse.csr_matrix((np.exp(-graph.cost[channel] / 0.3), (graph.tail, graph.neighbour)), shape=(n, n))
        assert abs(a - a.T).max() == 0.0
        k = scipy.sparse.diags(graph.degree.astype(float)) - a
        assert np.all(np.asarray(k.sum(axis=1)).ravel() > 0)  # strictly diagonally dominant, off-diagonals < 0


@pytest.mark.parametrize("temperature", [0.1, 0.3, 1.0, 2.5])
def test_the_solve_equals_a_direct_solve_of_the_symmetric_system(temperature: float) -> None:
    """(Deg − A_T) y = b with z = Deg·y (the module doc's symmetric form), by spsolve: z to 1e-8 relative."""
    occupancy, kappa, seeds, depth = _random_grid(19, side=7)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth)
    adjacency = voxel_adjacency(occupancy, 0.5)
    soft = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=temperature)
    graph = adjacency.graph(kappa)
    nodes = adjacency.node_of()[seeds]
    n = graph.n_nodes
    degree = graph.degree.astype(float)
    for channel in range(3):
        a = scipy.sparse.csr_matrix((np.exp(-graph.cost[channel] / temperature), (graph.tail, graph.neighbour)),
                                    shape=(n, n))
        b = np.zeros(n)
        b[nodes] = np.exp(-depth[:, channel] / temperature)
        z = degree * scipy.sparse.linalg.spsolve((scipy.sparse.diags(degree) - a).tocsc(), b)
        got = np.exp(-soft[channel].reshape(-1)[adjacency.voxels] / temperature)
        reached = z > 0
        assert np.array_equal(got > 0, reached)
        np.testing.assert_allclose(got[reached], z[reached], rtol=1e-8, atol=0)


def test_rows_kept_across_temperatures_give_the_same_answer_and_are_never_stale() -> None:
    occupancy, kappa, seeds, depth = _random_grid(23, side=7)
    adjacency = voxel_adjacency(occupancy, 0.5)
    paths = shortest_optical_paths(occupancy, kappa, 0.5, seeds, depth)
    rows = soft_paths.SoftRows()
    for temperature in (0.3, 1.0, 0.05):
        kept = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=temperature, rows=rows)
        fresh = soft_optical_depth(adjacency, kappa, paths, seeds, depth, temperature=temperature)
        reached = np.isfinite(fresh)
        assert np.array_equal(np.isfinite(kept), reached)
        np.testing.assert_allclose(kept[reached], fresh[reached], rtol=0, atol=1e-12)
    assert sorted(rows.channels) == [0, 1, 2]
    laid_out = rows.channels[0]
    # Another light (other seeds, another exact solve) with the same rows object: laid out again, not reused.
    other_seeds = np.flatnonzero(occupancy)[:2]
    other = shortest_optical_paths(occupancy, kappa, 0.5, other_seeds, np.zeros(2))
    moved = soft_optical_depth(adjacency, kappa, other, other_seeds, np.zeros(2), temperature=0.3, rows=rows)
    expected = soft_optical_depth(adjacency, kappa, other, other_seeds, np.zeros(2), temperature=0.3)
    assert rows.channels[0] is not laid_out
    assert rows.channels[0].buffers[1] is laid_out.buffers[1]  # written over: the old light's rows are not used again
    np.testing.assert_array_equal(np.isfinite(moved), np.isfinite(expected))
    np.testing.assert_allclose(moved[np.isfinite(moved)], expected[np.isfinite(expected)], rtol=0, atol=1e-12)
