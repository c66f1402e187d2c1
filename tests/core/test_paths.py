"""The solver against scipy.sparse.csgraph.dijkstra with a virtual super-source."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from sss_core.errors import SSSInputError
from sss_core.solver.buckets import EMPTY, MAX_PHASES, slab_owner, solve_slabs
from sss_core.solver.graph import edge_clearance, linear_offsets, scipy_graph, segment_voxels, stencil
from sss_core.solver.paths import prepare_medium, shortest_optical_paths, trace_path, unobstructed_voxels


def scipy_depth(occupancy, kappa, h, seeds, depth, neighbourhood):
    out = np.full((kappa.shape[-1], occupancy.size), np.inf)
    for channel in range(kappa.shape[-1]):
        matrix, nodes = scipy_graph(occupancy, kappa, h, seeds, depth[:, channel], neighbourhood=neighbourhood,
                                    channel=channel)
        out[channel, nodes] = dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0
    return out


def random_problem(seed: int, shape=(13, 11, 9), fill=0.7, n_seeds=12, contrast=20.0):
    rng = np.random.default_rng(seed)
    occupancy = np.zeros(shape, dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = rng.random(tuple(s - 2 for s in shape)) < fill
    kappa = rng.uniform(1.0, contrast, (*shape, 3)) * 0.05
    seeds = rng.choice(np.flatnonzero(occupancy), n_seeds, replace=False)
    depth = rng.uniform(0.0, 4.0, (n_seeds, 3))
    return occupancy, kappa, 0.6, seeds, depth


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("algorithm", ["buckets", "heap"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_solver_equals_scipy_on_random_heterogeneous_grids(neighbourhood, algorithm, seed):
    occupancy, kappa, h, seeds, depth = random_problem(seed)
    paths = shortest_optical_paths(occupancy, kappa, h, seeds, depth, neighbourhood=neighbourhood, algorithm=algorithm)
    assert paths.algorithm == algorithm
    expected = scipy_depth(occupancy, kappa, h, seeds, depth, neighbourhood)
    ours = paths.depth_by_channel.reshape(3, -1)
    assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("seed", [0, 1])
def test_parallel_solver_equals_scipy_on_random_low_contrast_grids(neighbourhood, seed):
    # A grid wide enough for several checkerboard blocks, so fronts cross between threads many times. The longest
    # edge of 290 (|(3, 3, 2)| = 4.7 voxels) spans more buckets, so its ring fits a smaller contrast.
    contrast = 1.05 if neighbourhood == 290 else 1.4
    occupancy, kappa, h, seeds, depth = random_problem(seed, shape=(34, 30, 12), fill=0.8, n_seeds=40,
                                                       contrast=contrast)
    paths = shortest_optical_paths(occupancy, kappa, h, seeds, depth, neighbourhood=neighbourhood, algorithm="parallel")
    assert paths.algorithm == "parallel"
    expected = scipy_depth(occupancy, kappa, h, seeds, depth, neighbourhood)
    ours = paths.depth_by_channel.reshape(3, -1)
    assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("schedule", ["whole", "split"])
@pytest.mark.parametrize("rows", ["all voxels", "grown from one entry"])
def test_parallel_solver_equals_scipy_on_random_high_contrast_grids(monkeypatch, neighbourhood, schedule, rows):
    """A κ contrast of 20 (a ring of 64 to 128 buckets), as a veined marble and ketchup has, on the parallel solver.

    The whole-channel kernel's ring rows start at one entry in the second case, so every row is grown while
    light is being settled (and the seeds' row before it is filled), as a long ring on a large grid does.
    """
    from sss_core.solver import channels, choice
    from sss_core.solver import paths as paths_module

    monkeypatch.setattr(paths_module, "default_workers", lambda: 2)
    if schedule == "split":
        monkeypatch.setattr(choice, "SPLIT_MIN_VOXELS", 0)  # the third channel cut into two slabs
    if rows != "all voxels":
        monkeypatch.setattr(channels, "ring_rows", lambda n_occupied, n_buckets: 1)
    occupancy, kappa, h, seeds, depth = random_problem(neighbourhood, shape=(26, 22, 14), fill=0.8, n_seeds=30,
                                                       contrast=20.0)
    paths = shortest_optical_paths(occupancy, kappa, h, seeds, depth, neighbourhood=neighbourhood)
    assert paths.algorithm == "parallel"
    assert ("cut into 2 slabs" in paths.reason) == (schedule == "split")
    expected = scipy_depth(occupancy, kappa, h, seeds, depth, neighbourhood)
    ours = paths.depth_by_channel.reshape(3, -1)
    assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize(("n_slabs", "n_workers"), [(1, 1), (2, 2), (3, 2), (5, 1)])
def test_slab_solver_gives_the_same_answer_for_any_cut(axis, n_slabs, n_workers):
    occupancy, kappa, h, seeds, depth = random_problem(7, shape=(30, 26, 22), fill=0.85, n_seeds=25, contrast=1.2)
    kappa[...] = kappa[:1, :1, :1]  # homogeneous: the specialised edge weights
    medium = prepare_medium(occupancy, kappa, h, algorithm="parallel")
    assert medium.homogeneous
    owner = slab_owner(occupancy, axis, n_slabs)
    assert set(np.unique(owner[medium.occupancy > 0]).tolist()) == set(range(n_slabs))
    assert (owner[medium.occupancy == 0] == EMPTY).all()
    dist = np.empty((3, occupancy.size))
    pred = np.empty((3, occupancy.size), dtype=np.int32)
    phases = solve_slabs(medium.occupied, owner, n_slabs, medium.kappa, medium.steps, medium.lengths,
                         seeds.astype(np.int64), np.ascontiguousarray(depth.T), medium.deltas, medium.n_buckets,
                         medium.uniform_kappa, dist, pred, n_workers=n_workers)
    assert 1 <= phases < MAX_PHASES
    if n_slabs > 1:
        assert phases > 1  # light crossed a cut, so the exchange between slabs was exercised
    expected = scipy_depth(occupancy, kappa, h, seeds, depth, 26)
    assert np.array_equal(np.isfinite(dist), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(dist[finite], expected[finite], rtol=1e-9, atol=1e-12)
    # Every predecessor link is an edge of the graph whose weight closes the gap exactly.
    flat = np.flatnonzero(finite[0] & (pred[0] >= 0))
    a = np.stack(np.unravel_index(pred[0, flat], occupancy.shape), axis=1)
    b = np.stack(np.unravel_index(flat, occupancy.shape), axis=1)
    assert np.abs(b - a).max() == 1
    step = np.linalg.norm(b - a, axis=1)
    np.testing.assert_allclose(dist[0, flat], dist[0, pred[0, flat]] + h * step * kappa.reshape(-1, 3)[flat, 0],
                               rtol=1e-12)
    assert set(np.flatnonzero(finite[0] & (pred[0] < 0)).tolist()) <= set(seeds.tolist())


@pytest.mark.parametrize("algorithm", ["parallel", "buckets", "heap"])
def test_a_uniform_kappa_given_per_channel_equals_its_field(algorithm):
    occupancy, kappa, h, seeds, depth = random_problem(4, shape=(24, 20, 12), contrast=1.0)
    values = np.array([0.05, 0.11, 0.3])
    field = np.where(occupancy[..., None], values, 0.0)
    by_value = prepare_medium(occupancy, values, h, algorithm=algorithm)
    assert by_value.homogeneous and by_value.algorithm == algorithm
    assert by_value.kappa.shape[1] == (0 if algorithm == "parallel" else occupancy.size)  # no field unless needed
    from sss_core.solver.paths import solve_medium

    ours = solve_medium(by_value, seeds, depth).depth_by_channel.reshape(3, -1)
    expected = scipy_depth(occupancy, field, h, seeds, depth, 26)
    assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-12)


def test_parallel_solver_refuses_a_strong_contrast():
    occupancy, kappa, h, seeds, depth = random_problem(0, contrast=1000.0)
    with pytest.raises(SSSInputError, match="parallel solver needs a κ contrast"):
        shortest_optical_paths(occupancy, kappa, h, seeds, depth, algorithm="parallel")
    assert shortest_optical_paths(occupancy, kappa, h, seeds, depth).algorithm == "buckets"


@pytest.mark.parametrize("neighbourhood", [6, 26, 98])
def test_solver_equals_scipy_on_the_bunny(bunny_result, neighbourhood):
    grid, seeds = bunny_result.grid, bunny_result.seeds
    paths = shortest_optical_paths(grid.occupancy, bunny_result.kappa, grid.voxel_size, seeds.voxel_index,
                                   seeds.initial_depth, neighbourhood=neighbourhood)
    depth = np.repeat(seeds.initial_depth[:, None], 3, axis=1)
    expected = scipy_depth(grid.occupancy, bunny_result.kappa, grid.voxel_size, seeds.voxel_index, depth, neighbourhood)
    assert paths.algorithm == "parallel"
    ours = paths.depth_by_channel.reshape(3, -1)
    finite = np.isfinite(expected)
    assert finite.sum() == 3 * grid.n_occupied  # the bunny is one connected solid
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9)


def test_zero_attenuation_falls_back_to_the_heap_and_stays_exact():
    occupancy, kappa, h, seeds, depth = random_problem(5)
    kappa[..., 1] = 0.0  # a channel with no attenuation at all (spectralon in transport mode)
    paths = shortest_optical_paths(occupancy, kappa, h, seeds, depth)
    assert paths.algorithm == "heap"
    ours = paths.depth_by_channel.reshape(3, -1)
    # scipy drops explicit zero weights, so give it a negligible one instead.
    expected = scipy_depth(occupancy, np.where(kappa > 0, kappa, 1e-12), h, seeds, depth, 26)
    finite = np.isfinite(expected)
    assert np.array_equal(np.isfinite(ours), finite)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("neighbourhood", [26, 98])
@pytest.mark.parametrize(("algorithm", "contrast"), [("buckets", 20.0), ("parallel", 1.4), ("heap", 20.0)])
def test_predecessors_form_shortest_path_trees_ending_at_seeds(algorithm, contrast, neighbourhood):
    occupancy, kappa, h, seeds, depth = random_problem(3, shape=(26, 22, 9), contrast=contrast)
    paths = shortest_optical_paths(occupancy, kappa, h, seeds, depth, neighbourhood=neighbourhood, algorithm=algorithm)
    offsets = {tuple(o): float(np.linalg.norm(o)) for o in stencil(neighbourhood)}
    flat_kappa = kappa.reshape(-1, 3)
    d = paths.depth_by_channel.reshape(3, -1)
    reached = np.flatnonzero(np.isfinite(d[2]))
    rng = np.random.default_rng(0)
    for voxel in rng.choice(reached, 20, replace=False):
        path = trace_path(paths, int(voxel), channel=2)
        assert path[0] == voxel
        assert path[-1] in set(seeds.tolist())
        seed_row = int(np.flatnonzero(seeds == path[-1])[0])
        total = depth[seed_row, 2]
        for a, b in zip(path[::-1][:-1], path[::-1][1:], strict=False):
            offset = tuple(np.subtract(np.unravel_index(b, occupancy.shape), np.unravel_index(a, occupancy.shape)))
            total += h * offsets[offset] * (flat_kappa[a, 2] + flat_kappa[b, 2]) / 2
            # A long step's crossed voxels are occupied (no step over a hole).
            start = np.array(np.unravel_index(a, occupancy.shape))
            assert all(occupancy[tuple(start + cell)] for cell in segment_voxels(offset))
            assert d[2, b] == pytest.approx(total, rel=1e-12)
        assert d[2, voxel] == pytest.approx(total, rel=1e-12)


def test_unreachable_voxels_are_infinite_and_have_no_path():
    occupancy = np.zeros((8, 4, 4), dtype=bool)
    occupancy[1:3, 1:3, 1:3] = True
    occupancy[5:7, 1:3, 1:3] = True  # a separate island
    seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    paths = shortest_optical_paths(occupancy, np.ones((*occupancy.shape, 3)), 1.0, np.array([seed]), np.zeros(1))
    assert np.isinf(paths.optical_depth[5, 1, 1]).all()
    assert trace_path(paths, int(np.ravel_multi_index((5, 1, 1), occupancy.shape))).size == 0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"kappa": -1.0}, "non-negative"),
        ({"neighbourhood": 10}, "6, 18, 26, 98 or 290"),
        ({"neighbourhood": 27}, "must be 6, 18, 26, 98 or 290; got 27"),
        ({"neighbourhood": True}, "must be 6, 18, 26, 98 or 290; got True"),
        ({"seed_in_empty": True}, "empty voxel"),
        ({"no_padding": True}, "padding"),
    ],
)
def test_bad_solver_input_is_refused_with_a_sentence(change, message):
    occupancy = np.zeros((5, 5, 5), dtype=bool)
    occupancy[1:4, 1:4, 1:4] = True
    kappa = np.ones((5, 5, 5, 3)) * change.get("kappa", 1.0)
    seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    if change.get("seed_in_empty"):
        seed = 0
    if change.get("no_padding"):
        occupancy[0, 0, 0] = True
    with pytest.raises(SSSInputError, match=message):
        shortest_optical_paths(occupancy, kappa, 1.0, np.array([seed]), np.zeros(1),
                               neighbourhood=change.get("neighbourhood", 26))


def test_a_later_solve_never_writes_into_a_result_still_held():
    occupancy, kappa, h, seeds, depth = random_problem(9, shape=(20, 18, 10), contrast=1.2)
    medium = prepare_medium(occupancy, kappa, h, algorithm="parallel")
    from sss_core.solver.paths import solve_medium

    first = solve_medium(medium, seeds, depth)
    kept = first.depth_by_channel.copy()
    for scale in (0.5, 2.0, 3.0, 4.0):  # more solves than the recycler keeps
        later = solve_medium(medium, seeds, depth * scale)
        assert not np.shares_memory(later.depth_by_channel, first.depth_by_channel)
    np.testing.assert_array_equal(first.depth_by_channel, kept)
    del first
    # Once nothing holds a result, its arrays are used again.
    again = solve_medium(medium, seeds, depth)
    np.testing.assert_array_equal(again.depth_by_channel, kept)


def test_recycled_arrays_from_another_grid_of_the_same_shape_are_reset():
    from sss_core.solver.paths import solve_medium

    first_occupancy, kappa, h, seeds, depth = random_problem(11, shape=(22, 18, 10), fill=0.9, contrast=1.0)
    second_occupancy = first_occupancy.copy()
    second_occupancy[:, :9] = False  # half the voxels that held finite depths are empty now
    kept = seeds[second_occupancy.reshape(-1)[seeds]]
    addresses = []
    for occupancy, chosen in ((first_occupancy, seeds), (second_occupancy, kept)):
        medium = prepare_medium(occupancy, kappa[1, 1, 1], h, algorithm="parallel")
        picked = np.isin(seeds, chosen)
        paths = solve_medium(medium, chosen, depth[picked])
        ours = paths.depth_by_channel.reshape(3, -1)
        field = np.where(occupancy[..., None], kappa[1, 1, 1], 0.0)
        expected = scipy_depth(occupancy, field, h, chosen, depth[picked], 26)
        assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
        assert (paths.predecessor_by_channel.reshape(3, -1)[:, ~occupancy.reshape(-1)] == -1).all()
        finite = np.isfinite(expected)
        np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-12)
        addresses.append(paths.depth_by_channel.__array_interface__["data"][0])
        del paths, ours  # free for the next grid to recycle
    assert addresses[0] == addresses[1]  # the second grid did get the first one's arrays


@pytest.mark.parametrize("neighbourhood", [98, 290])
@pytest.mark.parametrize("n_slabs", [1, 15, 28])
def test_slab_solver_is_exact_when_long_edges_jump_over_whole_slabs(neighbourhood, n_slabs):
    # 28 slabs over 28 occupied layers: every slab is one layer thick, so an edge two or three voxels long reaches a
    # slab that is not adjacent, and its crossed voxels lie in a third.
    occupancy, kappa, h, seeds, depth = random_problem(8, shape=(30, 16, 12), fill=0.85, n_seeds=20, contrast=1.0)
    medium = prepare_medium(occupancy, kappa[1, 1, 1], h, neighbourhood=neighbourhood, algorithm="parallel")
    owner = slab_owner(occupancy, 0, n_slabs)
    layers = np.unique(owner.reshape(occupancy.shape)[1:-1], axis=None)
    assert len(layers[layers != EMPTY]) == n_slabs
    dist = np.empty((3, occupancy.size))
    pred = np.empty((3, occupancy.size), dtype=np.int32)
    phases = solve_slabs(medium.occupied, owner, n_slabs, medium.kappa, medium.steps, medium.lengths,
                         seeds.astype(np.int64), np.ascontiguousarray(depth.T), medium.deltas, medium.n_buckets,
                         medium.uniform_kappa, dist, pred, n_workers=2,
                         crossing=medium.crossing)
    assert phases < MAX_PHASES
    field = np.where(occupancy[..., None], kappa[1, 1, 1], 0.0)
    expected = scipy_depth(occupancy, field, h, seeds, depth, neighbourhood)
    assert np.array_equal(np.isfinite(dist), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(dist[finite], expected[finite], rtol=1e-9, atol=1e-12)
    # Some light did take a long edge straight into a slab that is not the next one.
    flat = np.flatnonzero(finite[0] & (pred[0] >= 0))
    jump = np.abs(owner[flat].astype(int) - owner[pred[0, flat]].astype(int))
    assert n_slabs == 1 or jump.max() >= 2


@pytest.mark.parametrize("neighbourhood", [98, 290])
@pytest.mark.parametrize("algorithm", ["parallel", "buckets", "heap"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_light_does_not_tunnel_through_a_one_voxel_gap(neighbourhood, algorithm, axis):
    # Two blocks apart by one empty layer: 26 neighbours cannot cross it, and no long edge may either.
    occupancy = np.zeros((11, 11, 11), dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    gap = [slice(None)] * 3
    gap[axis] = 5
    occupancy[tuple(gap)] = False
    seed = np.ravel_multi_index((2, 2, 2), occupancy.shape)
    paths = shortest_optical_paths(occupancy, np.full(3, 0.2), 1.0, np.array([seed]), np.zeros(1),
                                   neighbourhood=neighbourhood, algorithm=algorithm)
    depth = paths.optical_depth[..., 0]
    index = np.indices(occupancy.shape)[axis]
    assert np.isfinite(depth[occupancy & (index < 5)]).all()
    assert np.isinf(depth[occupancy & (index > 5)]).all()
    # With one voxel of the gap filled, light goes through that hole only.
    hole = [5, 5, 5]
    occupancy[tuple(hole)] = True
    paths = shortest_optical_paths(occupancy, np.full(3, 0.2), 1.0, np.array([seed]), np.zeros(1),
                                   neighbourhood=neighbourhood, algorithm=algorithm)
    expected = scipy_depth(occupancy, np.where(occupancy[..., None], 0.2, 0.0), 1.0, np.array([seed]), np.zeros((1, 3)),
                           neighbourhood)[0]
    ours = paths.depth_by_channel[0].reshape(-1)
    assert np.array_equal(np.isfinite(ours), np.isfinite(expected))
    np.testing.assert_allclose(ours[np.isfinite(ours)], expected[np.isfinite(expected)], rtol=1e-12)
    far = np.ravel_multi_index(tuple(7 if a == axis else 5 for a in range(3)), occupancy.shape)
    path = trace_path(paths, int(far))
    assert np.ravel_multi_index(tuple(hole), occupancy.shape) in path.tolist()


@pytest.mark.parametrize("algorithm", ["parallel", "buckets", "heap"])
def test_a_long_edge_needs_every_voxel_its_segment_crosses(algorithm):
    # (1, 1, 1) to (3, 2, 1) is the 98-stencil edge (2, 1, 0), |o| = √5; its segment crosses (2, 1, 1) and (2, 2, 1).
    assert segment_voxels((2, 1, 0)).tolist() == [[1, 0, 0], [1, 1, 0]]
    occupancy = np.zeros((5, 4, 3), dtype=bool)
    occupancy[1, 1, 1] = occupancy[3, 2, 1] = occupancy[2, 1, 1] = occupancy[2, 2, 1] = True
    seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    end = (3, 2, 1)

    def depth_at_end() -> float:
        paths = shortest_optical_paths(occupancy, np.ones(1), 1.0, np.array([seed]), np.zeros(1), neighbourhood=98,
                                       algorithm=algorithm)
        return float(paths.optical_depth[(*end, 0)])

    assert depth_at_end() == pytest.approx(np.sqrt(5), rel=1e-12)  # the straight edge
    occupancy[2, 2, 1] = False
    assert depth_at_end() == pytest.approx(1 + np.sqrt(2), rel=1e-12)  # around, through (2, 1, 1)
    occupancy[2, 2, 1], occupancy[2, 1, 1] = True, False
    assert depth_at_end() == pytest.approx(np.sqrt(2) + 1, rel=1e-12)  # around, through (2, 2, 1)


def test_the_crossed_voxels_lead_from_one_end_to_the_other_in_unit_steps():
    # What keeps a long edge inside the padded grid: each step changes every coordinate by at most one.
    for neighbourhood in (98, 290):
        start, crossed = edge_clearance(neighbourhood)
        for k, offset in enumerate(stencil(neighbourhood)):
            chain = np.vstack([[0, 0, 0], crossed[start[k]:start[k + 1]], offset])
            assert np.abs(np.diff(chain, axis=0)).max() == 1
            assert len(chain) - 2 >= (np.abs(offset).max() - 1)  # at least one voxel per layer between the ends
    assert linear_offsets((4, 5, 6), edge_clearance(26)[1]).size == 0


def test_a_wider_stencil_never_lengthens_a_path():
    # 290 holds every edge of 98, which holds every edge of 26 (same crossed-voxel rule), so depths only fall.
    occupancy, kappa, h, seeds, depth = random_problem(12, shape=(16, 14, 12), fill=0.75)
    by_stencil = {n: shortest_optical_paths(occupancy, kappa, h, seeds, depth, neighbourhood=n).depth_by_channel
                  for n in (6, 18, 26, 98, 290)}
    reached = np.isfinite(by_stencil[26])
    for wide in (98, 290):  # a long edge's crossed voxels chain its ends by 26-steps: nothing new is reached
        assert np.array_equal(np.isfinite(by_stencil[wide]), reached)
    for narrow, wide in ((6, 18), (18, 26), (26, 98), (98, 290)):
        assert np.all(by_stencil[wide][reached] <= by_stencil[narrow][reached] * (1 + 1e-12))
    assert np.any(by_stencil[98][reached] < by_stencil[26][reached] * (1 - 1e-3))  # and some fall noticeably


@pytest.mark.parametrize("neighbourhood", [98, 290])
def test_the_unobstructed_voxels_are_exactly_where_no_edge_can_be_blocked(neighbourhood):
    # The solvers skip the per-edge check from these voxels, so every edge from them must cross occupied voxels only;
    # and every voxel left out has some edge that crosses an empty voxel (none is checked needlessly).
    occupancy = random_problem(13, shape=(16, 15, 14), fill=0.995)[0]
    flags = unobstructed_voxels(occupancy, neighbourhood).reshape(occupancy.shape)
    start, crossed = edge_clearance(neighbourhood)
    padded = np.pad(occupancy, 3)
    centres = np.argwhere(occupancy) + 3
    all_clear = np.ones(len(centres), dtype=bool)
    for cell in np.unique(crossed, axis=0):
        all_clear &= padded[tuple((centres + cell).T)]
    assert np.array_equal(flags[occupancy].astype(bool), all_clear)
    assert 0 < flags.sum() < occupancy.sum()
    assert not flags[~occupancy].any()
    # Deep inside a solid block, every voxel is flagged.
    block = np.zeros((12, 12, 12), dtype=bool)
    block[1:-1, 1:-1, 1:-1] = True
    reach = int(np.abs(crossed).max())
    inner = unobstructed_voxels(block, neighbourhood).reshape(block.shape).astype(bool)
    expected = np.zeros_like(block)
    expected[1 + reach:-1 - reach, 1 + reach:-1 - reach, 1 + reach:-1 - reach] = True
    assert np.array_equal(inner, expected)
