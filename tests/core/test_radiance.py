"""Radiance at mesh vertices: exact small cases for the trilinear rule and the nearest-reached fallback."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.geometry.voxelize import VoxelGrid
from sss_core.shading.radiance import radiance_field, sample_at_points, vertex_radiance, vertex_sampler


def _grid_with_depth(seed: int) -> tuple[VoxelGrid, np.ndarray]:
    rng = np.random.default_rng(seed)
    occupancy = np.zeros((12, 16, 9), dtype=bool)
    occupancy[2:6, 2:8, 2:7] = True  # a reached block
    occupancy[8:11, 3:6, 3:6] = True  # two separate blocks that no path reaches, beside it along x and y
    occupancy[2:6, 11:14, 3:6] = True
    depth = np.full((3, *occupancy.shape), np.inf)
    depth[:, occupancy] = rng.uniform(0.0, 3.0, size=(3, int(occupancy.sum())))
    depth[:, 8:11, 3:6, 3:6] = np.inf
    depth[:, 2:6, 11:14, 3:6] = np.inf
    return VoxelGrid(occupancy, np.array([-1.0, 0.5, 2.0]), 0.5), depth


def test_vertex_radiance_is_trilinear_over_reached_corners_and_else_the_nearest_reached_voxel():
    grid, depth = _grid_with_depth(0)
    rng = np.random.default_rng(1)
    # Points inside and around the reached block, and inside the unreached one (the fallback).
    local = np.concatenate([rng.uniform([1.0, 1.0, 1.0], [11.0, 9.0, 8.0], size=(400, 3)),
                            rng.uniform([8.0, 3.0, 3.0], [10.0, 5.0, 5.0], size=(30, 3)),
                            rng.uniform([2.0, 11.0, 3.0], [5.0, 13.0, 5.0], size=(30, 3))])
    points = grid.origin + local * grid.voxel_size
    intensity = np.array([1.0, 0.5, 2.0])
    got = vertex_radiance(grid, depth, intensity, points)
    reached = grid.occupancy & np.isfinite(depth[0])
    field = radiance_field(np.moveaxis(depth, 0, -1), intensity)
    # The reference: scipy's tree over every reached voxel, through the general sampler.
    expected = sample_at_points(grid, field, points, valid=reached)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # Brute force for the fallback: points in the unreached block are 3 voxels or more from any reached one.
    local = (points - grid.origin) / grid.voxel_size
    in_block = np.all((local > [8.0, 3.0, 3.0]) & (local < [10.0, 5.0, 5.0]), axis=1)
    in_block |= np.all((local > [2.0, 11.0, 3.0]) & (local < [5.0, 13.0, 5.0]), axis=1)
    assert in_block.sum() >= 60
    centres = grid.centres(np.flatnonzero(reached))
    nearest = np.argmin(((points[in_block, None] - centres[None]) ** 2).sum(-1), axis=1)
    np.testing.assert_allclose(got[in_block], field.reshape(-1, 3)[np.flatnonzero(reached)[nearest]], rtol=1e-12)


def test_nothing_reached_gives_black_vertices():
    grid, depth = _grid_with_depth(2)
    depth[:] = np.inf
    points = grid.centres(np.flatnonzero(grid.occupancy))[:10]
    np.testing.assert_array_equal(vertex_radiance(grid, depth, np.ones(3), points), 0.0)


@pytest.mark.parametrize("seed", [3, 4])
def test_radiance_at_a_reached_voxel_centre_is_its_own(seed):
    grid, depth = _grid_with_depth(seed)
    index = np.flatnonzero(grid.occupancy & np.isfinite(depth[0]))[::7]
    got = vertex_radiance(grid, depth, np.ones(3), grid.centres(index))
    np.testing.assert_allclose(got, np.exp(-depth.reshape(3, -1)[:, index].T), rtol=1e-12)


def test_a_sampler_kept_across_solves_gives_what_a_fresh_one_gives():
    # The pipeline keeps one sampler per grid and mesh while the light moves: which corners are reached changes.
    grid, first = _grid_with_depth(5)
    _, second = _grid_with_depth(6)
    second[:, 2:4] = np.inf  # part of the block reached before is not now
    points = grid.origin + np.random.default_rng(7).uniform([1.0, 1.0, 1.0], [11.0, 9.0, 8.0], (300, 3)) * grid.voxel_size
    sampler = vertex_sampler(grid, points)
    assert len(sampler.voxels) == len(set(sampler.voxels.tolist()))  # each corner voxel once
    assert grid.occupancy.reshape(-1)[sampler.voxels].all()
    for depth in (first, second):
        np.testing.assert_array_equal(vertex_radiance(grid, depth, np.ones(3), points, sampler=sampler),
                                      vertex_radiance(grid, depth, np.ones(3), points))
        reached = grid.occupancy & np.isfinite(depth[0])
        expected = sample_at_points(grid, radiance_field(np.moveaxis(depth, 0, -1), np.ones(3)), points, valid=reached)
        np.testing.assert_allclose(vertex_radiance(grid, depth, np.ones(3), points, sampler=sampler), expected,
                                   rtol=1e-12)
