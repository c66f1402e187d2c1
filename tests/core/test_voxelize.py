from __future__ import annotations

import math

import numpy as np
import pytest

from sss_core.data import load_bunny, load_sphere, load_torus
from sss_core.errors import SSSInputError
from sss_core.mesh import scale_to_mm
from sss_core.voxelize import solid_voxelize


def test_grid_has_padding_and_resolution_along_the_longest_side():
    mesh = scale_to_mm(load_torus(), size_mm=40.0)
    grid = solid_voxelize(mesh, resolution=40)
    assert grid.voxel_size == pytest.approx(1.0)
    assert max(grid.shape) == 42
    assert not grid.occupancy[[0, -1]].any()
    assert not grid.occupancy[:, [0, -1]].any()
    assert not grid.occupancy[:, :, [0, -1]].any()


@pytest.mark.parametrize("method", ["parity", "occupancy"])
def test_sphere_voxel_volume_matches_the_mesh(method):
    mesh = scale_to_mm(load_sphere(), size_mm=30.0)
    grid = solid_voxelize(mesh, resolution=48, method=method)
    assert grid.n_occupied * grid.voxel_size**3 == pytest.approx(mesh.volume(), rel=0.01)
    centres = grid.centres(np.flatnonzero(grid.occupancy))
    assert np.linalg.norm(centres, axis=1).max() < 15.0


def test_parity_and_occupancy_agree_on_the_bunny_without_stray_voxels():
    mesh = scale_to_mm(load_bunny(), size_mm=50.0)
    parity = solid_voxelize(mesh, resolution=64, method="parity")
    occupancy = solid_voxelize(mesh, resolution=64, method="occupancy")
    differ = np.count_nonzero(parity.occupancy != occupancy.occupancy)
    assert differ <= 0.001 * parity.n_occupied
    # No stray voxels: every occupied voxel has an occupied face neighbour and the solid is one piece.
    from scipy import ndimage

    labels, count = ndimage.label(parity.occupancy)
    assert count == 1
    assert parity.n_occupied * parity.voxel_size**3 == pytest.approx(mesh.volume(), rel=0.02)


def test_torus_hole_stays_empty():
    mesh = scale_to_mm(load_torus(), size_mm=28.0)  # major radius 10 mm, minor 4 mm
    grid = solid_voxelize(mesh, resolution=56)
    centre = tuple(np.array(grid.shape) // 2)
    assert not grid.occupancy[centre]
    assert grid.n_occupied * grid.voxel_size**3 == pytest.approx(2 * math.pi**2 * 10 * 4**2, rel=0.02)


@pytest.mark.parametrize("resolution", [4, 7, 513, 64.5])
def test_resolution_out_of_range_is_refused(resolution):
    with pytest.raises(SSSInputError, match="resolution must be a whole number from 8 to 512"):
        solid_voxelize(load_sphere(), resolution=resolution)
