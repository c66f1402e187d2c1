"""Every algorithm the one selection point (sss_core.solver.choice) can choose, reached through it, against scipy.

Each is reached twice: by the override (``algorithm=``, recorded as "asked for") and by the natural rule on a
grid shaped to trigger it, and each result equals scipy.sparse.csgraph.dijkstra on every stencil.
"""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings
from sss_core.solver import buckets, choice, paths
from sss_core.solver.choice import EdgeRange, choose_algorithm
from sss_core.solver.paths import NumbaSolver

from .test_paths import random_problem, scipy_depth

#: Each case: the algorithm, what the selection point is asked for when overridden, and the phrase its natural
#: reason holds.
CASES = {
    "heap": ("heap", "some κ is 0"),
    "buckets": ("buckets", "more than the parallel solver's 256"),
    "parallel-whole": ("parallel", "every channel whole"),
    "parallel-split": ("parallel", "cut into 4 slabs"),
    "parallel-one-slab": ("parallel", "did not settle within 1 phases, so solved again in one slab"),
}


def problem(case: str, neighbourhood: int, seed: int):
    """A tiny random heterogeneous grid whose κ makes the natural rule choose ``case``."""
    # The ring holds the longest edge over the shortest times the κ contrast: 290's (|(3, 3, 2)| = 4.7) fits less.
    low_contrast = 1.05 if neighbourhood == 290 else 1.4
    contrast = {"heap": 20.0, "buckets": 1000.0}.get(case, low_contrast)
    occupancy, kappa, h, seeds, depth = random_problem(seed + neighbourhood, shape=(14, 12, 9), fill=0.75,
                                                       n_seeds=10, contrast=contrast)
    if case == "heap":
        kappa[..., 1] = 0.0  # a channel with no attenuation: no bucket width fits
    return occupancy, kappa, h, seeds, depth


@pytest.fixture
def schedule_for(monkeypatch):
    """Make the grid's size and the threads trigger the case's schedule, whatever machine runs the test."""

    def apply(case: str) -> None:
        if case in ("parallel-split", "parallel-one-slab"):
            monkeypatch.setattr(choice, "SPLIT_MIN_VOXELS", 0)  # tiny grids are cut as large ones are
            monkeypatch.setattr(paths, "default_workers", lambda: 4)  # 3 channels on 4 threads: each cut in 4
        else:
            monkeypatch.setattr(paths, "default_workers", lambda: 2)
        if case == "parallel-one-slab":
            monkeypatch.setattr(buckets, "MAX_PHASES", 1)  # no cut settles in one phase once light crosses it

    return apply


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("route", ["asked", "natural"])
@pytest.mark.parametrize("case", list(CASES))
def test_every_algorithm_the_selection_point_chooses_equals_scipy(schedule_for, case, route, neighbourhood):
    name, natural_reason = CASES[case]
    schedule_for(case)
    occupancy, kappa, h, seeds, depth = problem(case, neighbourhood, seed=3)
    solver = NumbaSolver(name if route == "asked" else "auto")
    medium = solver.prepare(occupancy, kappa, h, neighbourhood=neighbourhood)
    result = solver.solve(medium, seeds, depth)
    assert result.algorithm == name
    if route == "asked":
        assert result.reason.startswith("asked for")
    else:
        assert natural_reason in result.reason
    if case == "parallel-one-slab":
        assert result.reason.endswith("so solved again in one slab")
    # scipy drops explicit zero weights, so it is given a negligible one instead.
    expected = scipy_depth(occupancy, np.where(kappa > 0, kappa, 1e-12), h, seeds, depth, neighbourhood)
    ours = result.depth_by_channel.reshape(3, -1)
    finite = np.isfinite(expected)
    assert np.array_equal(np.isfinite(ours), finite)
    np.testing.assert_allclose(ours[finite], expected[finite], rtol=1e-9, atol=1e-9)
    assert (result.predecessor_by_channel.reshape(3, -1)[:, ~occupancy.reshape(-1)] == -1).all()


def test_the_choice_is_made_again_when_the_threads_change(monkeypatch):
    occupancy, kappa, h, seeds, depth = problem("parallel-whole", 26, seed=5)
    monkeypatch.setattr(choice, "SPLIT_MIN_VOXELS", 0)
    monkeypatch.setattr(paths, "default_workers", lambda: 1)
    medium = NumbaSolver().prepare(occupancy, kappa, h)
    assert medium.choice.n_workers == 1 and "one thread" in medium.choice.reason
    monkeypatch.setattr(paths, "default_workers", lambda: 2)
    result = NumbaSolver().solve(medium, seeds, depth)
    assert result.reason.endswith("2 channels whole, one per thread, and 1 cut into 2 slabs")
    expected = scipy_depth(occupancy, kappa, h, seeds, depth, 26)
    np.testing.assert_allclose(result.depth_by_channel.reshape(3, -1), expected, rtol=1e-9, atol=1e-12)


def edges(lightest, heaviest, n_occupied=1000):
    return EdgeRange(np.asarray(lightest, float), np.asarray(heaviest, float), n_occupied, 26, 3 ** -0.5)


@pytest.mark.parametrize(
    ("edge_range", "n_workers", "name", "reason"),
    [
        (edges([0.1] * 3, [0.17] * 3), 1, "parallel", "every channel's ring fits 4 buckets (at most 256): every "
                                                     "channel whole on one thread"),
        (edges([0.1] * 3, [0.17] * 3), 3, "parallel", "every channel whole, one per thread"),
        (edges([0.1] * 3, [0.17] * 3), 2, "parallel", "every channel whole, one per thread (fewer than 150000 "
                                                     "occupied voxels to cut)"),
        (edges([0.1] * 3, [0.17] * 3, 150_000), 2, "parallel", "2 channels whole, one per thread, and 1 cut into "
                                                               "2 slabs"),
        (edges([0.1], [0.17], 150_000), 2, "parallel", ": 1 channel cut into 2 slabs"),
        (edges([0.1] * 3, [1.0] * 3), 2, "parallel", "ring fits 16 buckets (at most 256): every channel whole, one per "
                                                    "thread (fewer than 150000 occupied voxels to cut)"),
        (edges([0.01] * 3, [10.0] * 3), 2, "buckets", "needs a ring of 1024 buckets, more than the parallel solver's 256"),
        (edges([0.1, 0.0, 0.1], [1.0] * 3), 2, "heap", "some κ is 0, so no bucket width fits"),
        (edges([1e-9] * 3, [1.0] * 3), 2, "heap", f"span more than {choice.MAX_BUCKETS} buckets"),
        (edges([np.inf] * 3, [-np.inf] * 3, 0), 2, "heap", "no voxel is occupied"),
    ],
)
def test_each_rule_gives_its_algorithm_and_says_why(edge_range, n_workers, name, reason):
    chosen = choose_algorithm(edge_range, n_workers=n_workers)
    assert chosen.name == name
    assert chosen.reason.endswith(reason)
    assert (chosen.deltas > 0).all() == (name != "heap")


@pytest.mark.parametrize(
    ("requested", "edge_range", "message"),
    [
        ("parallel", edges([0.01] * 3, [10.0] * 3), "parallel solver needs a κ contrast .* so use 'buckets'"),
        ("buckets", edges([0.1, 0.0, 0.1], [1.0] * 3), "bucket solvers need every κ > 0 .* use 'heap'"),
        ("fastest", edges([0.1] * 3, [0.17] * 3), "Unknown solver algorithm 'fastest'; use auto, parallel"),
    ],
)
def test_an_override_that_cannot_run_is_refused_in_one_sentence(requested, edge_range, message):
    with pytest.raises(SSSInputError, match=message):
        choose_algorithm(edge_range, n_workers=2, requested=requested)


def test_the_run_statistics_say_which_solver_ran_and_why():
    statistics = run_scene(SceneSettings(model="sphere", resolution=14, shadow_map_resolution=64)).statistics()
    assert statistics["solver"] == "parallel"
    assert statistics["solver_reason"].startswith("every channel's ring fits")
