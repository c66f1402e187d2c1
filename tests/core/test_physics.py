"""Analytic cases: slabs and a sphere.

Metrication of the stencils: a path along a grid axis is exact in every
neighbourhood (its edges have |o| = 1), so a slab lit face-on gives exactly
κ × (distance between the lit and the far layer of voxel centres), that is
κ (T − h) for a slab T thick with voxels of size h. Oblique paths are longer
than the straight line by at most 73.2 % (6), 22.5 % (18), 12.8 % (26),
4.94 % (98) or 2.48 % (290): see tests/core/test_metrication.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.lighting.light import Light
from sss_core.medium.material import PRESETS, attenuation
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.solver.paths import shortest_optical_paths

THICKNESS_MM = 10.0
H_MM = 1.0


@pytest.fixture(scope="module")
def slab_result():
    # load_slab is 4 x 4 x 1 units; 40 mm wide makes it 10 mm thick, and resolution 40 makes h = 1 mm.
    settings = SceneSettings(model="slab", size_mm=40.0, resolution=40, material="marble",
                             light=Light(direction=(0.0, 0.0, 1.0)), shadow_map_resolution=256)
    return Pipeline().update(settings)


def test_slab_grid_is_as_designed(slab_result):
    grid = slab_result.grid
    assert grid.voxel_size == pytest.approx(H_MM)
    assert grid.occupancy[grid.shape[0] // 2, grid.shape[1] // 2].sum() == THICKNESS_MM / H_MM


def test_slab_seeds_are_the_lit_face_at_full_irradiance(slab_result):
    grid, seeds = slab_result.grid, slab_result.seeds
    k = np.unravel_index(seeds.voxel_index, grid.shape)[2]
    top = grid.shape[2] - 2
    assert np.all(k == top)
    np.testing.assert_allclose(seeds.factor, 1.0, rtol=1e-6)


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
def test_slab_far_face_depth_is_kappa_times_thickness(slab_result, neighbourhood):
    grid, seeds = slab_result.grid, slab_result.seeds
    paths = shortest_optical_paths(grid.occupancy, slab_result.kappa, grid.voxel_size, seeds.voxel_index,
                                   seeds.initial_depth, neighbourhood=neighbourhood)
    marble = PRESETS["marble"]
    kappa = attenuation(np.array(marble.sigma_s_prime), np.array(marble.sigma_a))
    i, j = grid.shape[0] // 2, grid.shape[1] // 2
    far = paths.optical_depth[i, j, 1]
    np.testing.assert_allclose(far, kappa * (THICKNESS_MM - H_MM), rtol=1e-6)
    # Depth grows linearly through the slab.
    column = paths.optical_depth[i, j, 1:-1, 0]
    np.testing.assert_allclose(np.diff(column), -kappa[0] * H_MM, rtol=1e-6)


@pytest.mark.parametrize("neighbourhood", [6, 26])
def test_two_layer_slab_adds_the_layers(slab_result, neighbourhood):
    grid, seeds = slab_result.grid, slab_result.seeds
    top_kappa, bottom_kappa = np.array([0.1, 0.2, 0.3]), np.array([1.0, 0.5, 2.0])
    kappa = np.zeros((*grid.shape, 3))
    z = np.arange(grid.shape[2])
    middle = grid.shape[2] // 2  # layers 1..5 below, 6..10 above
    kappa[..., :] = np.where((z >= middle)[None, None, :, None], top_kappa, bottom_kappa)
    kappa[~grid.occupancy] = 0.0
    paths = shortest_optical_paths(grid.occupancy, kappa, grid.voxel_size, seeds.voxel_index,
                                   seeds.initial_depth, neighbourhood=neighbourhood)
    half = THICKNESS_MM / 2 - H_MM / 2  # centre-to-centre length within each layer
    i, j = grid.shape[0] // 2, grid.shape[1] // 2
    np.testing.assert_allclose(paths.optical_depth[i, j, 1], top_kappa * half + bottom_kappa * half, rtol=1e-6)


@pytest.fixture(scope="module")
def sphere_result():
    settings = SceneSettings(model="sphere", size_mm=20.0, resolution=32, material="skin1",
                             light=Light(direction=(1.0, 0.0, 0.0)), shadow_map_resolution=256)
    return Pipeline().update(settings)


def test_sphere_unlit_side_is_darker_than_lit_side(sphere_result):
    normals = sphere_result.mesh.vertex_normals()
    towards_light = normals @ np.array([1.0, 0.0, 0.0])
    luminance = sphere_result.vertex_radiance.mean(axis=1)
    lit, unlit = luminance[towards_light > 0.5].mean(), luminance[towards_light < -0.5].mean()
    assert lit > 20 * unlit > 0


def test_sphere_radiance_falls_monotonically_away_from_the_light(sphere_result):
    grid = sphere_result.grid
    centre = np.array(grid.shape) // 2
    line = sphere_result.radiance[:, centre[1], centre[2], 0]
    inside = grid.occupancy[:, centre[1], centre[2]]
    values = line[inside][::-1]  # from the lit +x side inwards
    assert np.all(np.diff(values) <= 1e-15)
