"""Metrication: how much longer than a straight line the shortest voxel path is, in 3-D.

A homogeneous block (κ = 1 mm⁻¹, h = 1 mm) lit at one corner voxel: the
solver's optical depth of every voxel is then the length of its shortest
lattice path from the corner. Over every direction the grid holds, the worst
ratio to the straight (Euclidean) distance must stay within the stencil's
bound and come close to it (so the figures on the docs' model page are the real ones):

- 290 neighbours (primitive offsets up to 3): |(1, √10−3, √11−√10)| = 1.0248
  (2.48 %), near (1, 0.16, 0.15);
- 98 neighbours (primitive offsets up to 2): |(1, √5−2, √6−√5)| = 1.0494
  (4.94 %), near (1, 0.24, 0.21);
- 26 neighbours: |(1, √2−1, √3−√2)| = 1.128 (12.8 %), near (1, 0.41, 0.32);
- 18 neighbours: √6/2 = 1.225 (22.5 %), along (1, 1, 1);
- 6 neighbours: √3 = 1.732 (73.2 %), along (1, 1, 1).

Each bound is |n| for the normal n (scaled to n·o = |o| on its offsets) of the
facet of the convex hull of the unit directions o/|o| nearest the origin:
for 98 the facet through (1, 0, 0), (2, 1, 0)/√5 and (2, 1, 1)/√6, for 290
through (1, 0, 0), (3, 1, 0)/√10 and (3, 1, 1)/√11. :func:`hull_bound`
computes the same from the stencil itself, and the test checks the two agree.

With 6, 26, 98 or 290 neighbours the bound holds for every offset (the worst
facets are unimodular triangles, so a lattice offset in their cone is a whole
number of steps along each of the three); with 18 it holds where a+b+c is
even, and elsewhere the path is at most 1 − √2/2 voxel longer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from sss_core.solver.graph import stencil
from sss_core.solver.paths import shortest_optical_paths

SIDE = 24  # occupied voxels along each side; offsets from the corner up to SIDE - 1
BOUNDS = {
    290: math.sqrt(1 + (math.sqrt(10) - 3) ** 2 + (math.sqrt(11) - math.sqrt(10)) ** 2),
    98: math.sqrt(1 + (math.sqrt(5) - 2) ** 2 + (math.sqrt(6) - math.sqrt(5)) ** 2),
    26: math.sqrt(1 + (math.sqrt(2) - 1) ** 2 + (math.sqrt(3) - math.sqrt(2)) ** 2),
    18: math.sqrt(6) / 2,
    6: math.sqrt(3),
}
WORST_DIRECTIONS = {
    290: (1.0, math.sqrt(10) - 3, math.sqrt(11) - math.sqrt(10)),
    98: (1.0, math.sqrt(5) - 2, math.sqrt(6) - math.sqrt(5)),
    26: (1.0, math.sqrt(2) - 1, math.sqrt(3) - math.sqrt(2)),
    18: (1.0, 1.0, 1.0),
    6: (1.0, 1.0, 1.0),
}


def hull_bound(neighbourhood: int) -> float:
    """The stencil's worst overestimate: 1 / the inradius of the hull of its unit directions."""
    offsets = stencil(neighbourhood).astype(float)
    hull = ConvexHull(offsets / np.linalg.norm(offsets, axis=1)[:, None])
    return float(1.0 / (-hull.equations[:, 3]).min())


@pytest.mark.parametrize("neighbourhood", [290, 98, 26, 18, 6])
def test_the_closed_form_bounds_are_the_stencils_hull_bounds(neighbourhood):
    assert hull_bound(neighbourhood) == pytest.approx(BOUNDS[neighbourhood], rel=1e-12)


@pytest.mark.parametrize("neighbourhood", [290, 98, 26, 18, 6])
def test_oblique_straight_paths_are_overestimated_by_at_most_the_stencils_bound(neighbourhood):
    occupancy = np.zeros((SIDE + 2,) * 3, dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    corner = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    paths = shortest_optical_paths(occupancy, np.ones((1,)), 1.0, np.array([corner]), np.zeros(1),
                                   neighbourhood=neighbourhood)
    depth = paths.optical_depth[1:-1, 1:-1, 1:-1, 0]
    offsets = np.stack(np.meshgrid(*(np.arange(SIDE),) * 3, indexing="ij"), axis=-1).astype(float)
    distance = np.linalg.norm(offsets, axis=-1)
    far = distance >= SIDE / 2  # near the corner, few directions exist and rounding to the lattice dominates
    ratio = depth[far] / distance[far]
    assert np.all(ratio >= 1.0 - 1e-12), "a lattice path cannot be shorter than the straight line"
    if neighbourhood != 18:  # the bound holds at every offset, near the corner too
        some = distance > 0
        assert (depth[some] / distance[some]).max() <= BOUNDS[neighbourhood] + 1e-12
    if neighbourhood == 18:
        # Diagonal steps change a+b+c by 2: an offset of odd a+b+c (such as (n, n, n), n odd) needs one axis step
        # more, at most 1 − √2/2 longer than the bound's path. The bound holds for the even offsets.
        excess = depth[far] - BOUNDS[18] * distance[far]
        assert excess.max() <= 1 - math.sqrt(2) / 2 + 1e-9
        far &= offsets.sum(axis=-1) % 2 == 0
        ratio = depth[far] / distance[far]
    worst = float(ratio.max())
    assert worst <= BOUNDS[neighbourhood] + 1e-12
    assert worst >= BOUNDS[neighbourhood] - 0.002, f"{neighbourhood}: worst {worst:.4f}, bound {BOUNDS[neighbourhood]:.4f}"
    # The worst voxel lies along the direction the analysis names (within the lattice's rounding).
    where = offsets[far][int(np.argmax(ratio))]
    expected = np.sort(np.asarray(WORST_DIRECTIONS[neighbourhood]))[::-1]
    expected /= np.linalg.norm(expected)
    assert np.dot(np.sort(where)[::-1] / np.linalg.norm(where), expected) > 0.999
    # Axis-aligned straight paths are exact in every stencil.
    np.testing.assert_allclose(depth[:, 0, 0], np.arange(SIDE))


def test_the_bounds_are_the_readmes_figures():
    assert [round(100 * (BOUNDS[n] - 1), 1) for n in (26, 18, 6)] == [12.8, 22.5, 73.2]
    assert [round(100 * (BOUNDS[n] - 1), 2) for n in (290, 98)] == [2.48, 4.94]


@pytest.mark.parametrize("neighbourhood", [290, 98, 26, 18, 6])
def test_the_bounds_every_text_reads_are_the_stencils_hull_bounds(neighbourhood):
    """sss_core.solver.graph.METRICATION_BOUNDS, which the captions, Help and --help print, is the bound tested above."""
    from sss_core.solver.graph import METRICATION_BOUNDS

    assert METRICATION_BOUNDS[neighbourhood] == pytest.approx(hull_bound(neighbourhood) - 1.0, rel=1e-12)
