"""The whole-channel kernel and the channels' schedule over the cores, against scipy's dijkstra."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.solver import choice as solver_choice
from sss_core.solver.channels import EMPTY, channel_state, solve_all_channels
from sss_core.solver.choice import choose_algorithm
from sss_core.solver.paths import prepare_medium, solve_medium

from .test_paths import random_problem, scipy_depth


def solve_with(medium, seeds, depth, *, n_workers):
    dist = np.full((medium.n_channels, medium.occupancy.size), np.inf)
    pred = np.full(dist.shape, -1, dtype=np.int32)
    # The schedule the one selection point gives for this many threads (always_split lets tiny grids be cut).
    split = choose_algorithm(medium.edges, n_workers=n_workers, requested="parallel").split_channels
    solve_all_channels(medium.occupied, medium.channel_state, medium.slab_owner(n_workers, 1) if split else None,
                       medium.kappa, medium.steps, medium.lengths, np.asarray(seeds, np.int64),
                       np.ascontiguousarray(depth.T), medium.deltas, medium.n_buckets, medium.uniform_kappa, dist, pred,
                       n_workers=n_workers, crossing=medium.crossing, split=split)
    return dist, pred


@pytest.fixture
def always_split(monkeypatch):
    """Split the left-over channel whatever the grid's size, so tiny grids take the path large ones take."""
    monkeypatch.setattr(solver_choice, "SPLIT_MIN_VOXELS", 0)


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("n_workers", [1, 2, 3, 4])
@pytest.mark.parametrize("homogeneous", [False, True])
def test_every_schedule_equals_scipy(always_split, neighbourhood, n_workers, homogeneous):
    contrast = 1.05 if neighbourhood == 290 else 1.4
    occupancy, kappa, h, seeds, depth = random_problem(neighbourhood + n_workers, shape=(26, 22, 11), fill=0.8,
                                                       n_seeds=30, contrast=contrast)
    if homogeneous:
        kappa = np.array([0.05, 0.08, 0.11])
    medium = prepare_medium(occupancy, kappa, h, neighbourhood=neighbourhood, algorithm="parallel")
    dist, pred = solve_with(medium, seeds, depth, n_workers=n_workers)
    full_kappa = np.broadcast_to(kappa, (*occupancy.shape, 3)) if homogeneous else kappa
    expected = scipy_depth(occupancy, full_kappa, h, seeds, depth, neighbourhood)
    assert np.array_equal(np.isfinite(dist), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(dist[finite], expected[finite], rtol=1e-9, atol=1e-12)
    # Every reached voxel but a seed has a predecessor one edge shorter; empty voxels keep none.
    assert (pred[:, ~occupancy.reshape(-1)] == -1).all()


def test_duplicate_seeds_keep_their_smallest_value_in_the_whole_kernel():
    occupancy = np.zeros((7, 7, 7), bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    medium = prepare_medium(occupancy, np.array([0.1, 0.2, 0.3]), 1.0, algorithm="parallel")
    seed = np.ravel_multi_index((3, 3, 3), occupancy.shape)
    dist, pred = solve_with(medium, [seed, seed], np.array([[2.0, 2.0, 2.0], [0.5, 0.7, 0.9]]), n_workers=2)
    assert dist[:, seed].tolist() == [0.5, 0.7, 0.9]
    assert (pred[:, seed] == -1).all()


def test_the_state_template_is_never_changed_by_a_solve():
    occupancy, kappa, h, seeds, depth = random_problem(3, contrast=1.4)
    medium = prepare_medium(occupancy, kappa, h, algorithm="parallel")
    before = medium.channel_state.copy()
    solve_medium(medium, seeds, depth)
    np.testing.assert_array_equal(medium.channel_state, before)
    assert set(np.unique(before)) <= {0, int(EMPTY)}
    np.testing.assert_array_equal(channel_state(occupancy) == 0, occupancy.reshape(-1))


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
def test_the_empty_shell_holds_every_empty_voxel_an_edge_can_end_in_and_nothing_occupied(neighbourhood):
    from sss_core.solver.graph import stencil

    occupancy, kappa, h, _, _ = random_problem(neighbourhood, shape=(15, 13, 12), fill=0.5)
    medium = prepare_medium(occupancy, kappa, h, neighbourhood=neighbourhood)
    shell = set(medium.empty_shell.tolist())
    padded = np.pad(occupancy, 3)
    ends = set()
    for offset in stencil(neighbourhood):
        moved = np.roll(padded, tuple(offset), axis=(0, 1, 2))[3:-3, 3:-3, 3:-3]  # voxels with an occupied p - offset
        ends |= set(np.flatnonzero(moved & ~occupancy).tolist())
    assert ends <= shell
    assert not occupancy.reshape(-1)[sorted(shell)].any()


def test_after_a_solve_every_empty_voxel_holds_plus_infinity_again():
    occupancy, kappa, h, seeds, depth = random_problem(8, contrast=1.4)
    medium = prepare_medium(occupancy, kappa, h, algorithm="parallel")
    paths = solve_medium(medium, seeds, depth)
    empty = ~occupancy
    assert (paths.depth_by_channel[:, empty] == np.inf).all()
    assert (paths.predecessor_by_channel[:, empty] == -1).all()

