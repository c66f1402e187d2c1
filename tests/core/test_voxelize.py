from __future__ import annotations

import math

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import mesh_from_arrays, scale_to_mm
from sss_core.geometry.models import load_box, load_bunny, load_sphere, load_torus
from sss_core.geometry.voxelize import scan_voxelize_occupancy, solid_voxelize


def test_grid_has_padding_and_resolution_along_the_longest_side():
    mesh = scale_to_mm(load_torus(), size_mm=40.0)
    grid = solid_voxelize(mesh, resolution=40)
    assert grid.voxel_size == pytest.approx(1.0)
    assert max(grid.shape) == 42
    assert not grid.occupancy[[0, -1]].any()
    assert not grid.occupancy[:, [0, -1]].any()
    assert not grid.occupancy[:, :, [0, -1]].any()


@pytest.mark.parametrize("method", ["scan", "parity", "occupancy"])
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


@pytest.mark.parametrize(
    ("name", "load", "resolution", "most"),
    [
        ("bunny", load_bunny, 64, 4),
        ("sphere", load_sphere, 64, 4),
        ("torus", load_torus, 64, 4),
        ("box", load_box, 32, 0),
        ("box 1x3x2", lambda: load_box(size=(1.0, 3.0, 2.0)), 48, 0),
    ],
)
def test_scan_conversion_matches_open3d_ray_parity(name, load, resolution, most):
    # Open3D's float32 rays may only disagree where a centre lies within float32 rounding of the surface.
    mesh = scale_to_mm(load(), size_mm=40.0)
    scan = solid_voxelize(mesh, resolution=resolution, method="scan")
    parity = solid_voxelize(mesh, resolution=resolution, method="parity")
    assert scan.shape == parity.shape
    assert np.count_nonzero(scan.occupancy != parity.occupancy) <= most, name
    assert scan.n_occupied > 0


def test_scan_columns_through_vertices_and_edges_cross_once():
    # A 4-unit box whose face grid has a vertex on every column line and an edge through many:
    # each column must cross the top and the bottom exactly once. The tie rule places a column on
    # the rim as if moved by (+ε, +ε²), so x = -2 and y = -2 are in and x = +2 and y = +2 out.
    box = load_box(size=(4.0, 4.0, 4.0), divisions=4)
    inside = scan_voxelize_occupancy(box, np.array([-3.0, -3.0, -3.5]), 1.0, (7, 7, 8))
    expected = np.zeros((7, 7, 8), dtype=bool)
    expected[1:5, 1:5, 2:6] = True  # x, y in -2..1; z centres -1.5..1.5
    np.testing.assert_array_equal(inside, expected)


def test_scan_ignores_the_orientation_of_the_faces():
    mesh = scale_to_mm(load_torus(), size_mm=30.0)
    flipped = mesh_from_arrays(mesh.vertices, mesh.faces[:, ::-1], name="flipped")
    np.testing.assert_array_equal(
        solid_voxelize(mesh, resolution=40).occupancy, solid_voxelize(flipped, resolution=40).occupancy
    )


def test_scan_keeps_a_given_voxel_size():
    mesh = scale_to_mm(load_sphere(), size_mm=20.0)
    grid = solid_voxelize(mesh, resolution=16, voxel_size=0.5)
    assert grid.voxel_size == 0.5
    assert grid.shape == (42, 42, 42)
    assert grid.n_occupied * 0.5**3 == pytest.approx(mesh.volume(), rel=0.03)


def test_unknown_voxelization_method_is_refused():
    with pytest.raises(SSSInputError, match="Unknown voxelization method 'rays'; use 'scan', 'parity' or 'occupancy'"):
        solid_voxelize(load_sphere(), resolution=16, method="rays")  # type: ignore[arg-type]


def test_scan_of_an_unwelded_mesh_is_the_same():
    # Every face with vertices of its own (as an STL file stores them): shared edges no longer share vertex
    # indices, only coordinates, and columns through them must still cross exactly once.
    box = load_box(size=(4.0, 4.0, 4.0), divisions=4)
    unwelded = mesh_from_arrays(box.vertices[box.faces].reshape(-1, 3), np.arange(3 * len(box.faces)).reshape(-1, 3))
    origin = np.array([-3.0, -3.0, -3.5])
    np.testing.assert_array_equal(scan_voxelize_occupancy(unwelded, origin, 1.0, (7, 7, 8)),
                                  scan_voxelize_occupancy(box, origin, 1.0, (7, 7, 8)))
    torus = scale_to_mm(load_torus(), size_mm=30.0)
    loose = mesh_from_arrays(torus.vertices[torus.faces].reshape(-1, 3), np.arange(3 * len(torus.faces)).reshape(-1, 3))
    np.testing.assert_array_equal(solid_voxelize(loose, resolution=48).occupancy,
                                  solid_voxelize(torus, resolution=48).occupancy)


# A diagonal through the column (1, 1) whose edge function, rounded, puts the column on the same side of it
# seen from either end: the two triangles must evaluate it from the same end, whatever their vertex indices.
DIAGONAL = (np.array([1.3036961372355746, 0.8540547880853835]), np.array([0.00618024416917784, 1.4775932818570983]))


def _unwelded_quad_on_the_diagonal():
    a, b = DIAGONAL
    across = np.array([b[1] - a[1], a[0] - b[0]])
    c, d = (a + b) / 2 + 0.8 * across, (a + b) / 2 - 0.8 * across
    corners = np.array([a, b, c, b, a, d])
    return corners, np.array([[0, 1, 2], [3, 4, 5]])


def test_a_column_through_an_unwelded_shared_edge_crosses_it_once():
    corners, faces = _unwelded_quad_on_the_diagonal()
    vertices = np.column_stack([corners, np.full(6, 0.5)])
    inside = scan_voxelize_occupancy(mesh_from_arrays(vertices, faces), np.zeros(3), 1.0, (3, 3, 3))
    np.testing.assert_array_equal(inside[1, 1], [False, True, True])
