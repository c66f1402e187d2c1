"""The .vti and .vtp files as another program sees them: PyVista reads them back, ranges are finite, paths trace."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import pyvista as pv

from sss_core.lighting.light import Light
from sss_core.outputs.io import surface_mesh, write_fields, write_surface
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings
from sss_core.solver.path_seeds import path_seed_index
from sss_core.solver.paths import shortest_optical_paths, trace_path

#: Two blobs on the x axis lit along it: the far one lies in the near one's shadow, so it has occupied voxels that no
#: light path reaches (the case that once wrote inf, and a "-nan inf" colour bar in PyVista).
SHADOWED = SceneSettings(model="blobs", resolution=16, shadow_map_resolution=64, light=Light(direction=(1.0, 0.0, 0.0)))
VTI_ARRAYS = {"occupancy": 1, "kappa": 3, "seed_irradiance": 3, "optical_depth": 3, "radiance": 3, "predecessor": 3,
              "seed_index": 3}
VTP_ARRAYS = {"radiance": 3, "seed_irradiance": 3, "optical_depth": 3}


@pytest.fixture(scope="module")
def shadowed():  # type: ignore[no-untyped-def]
    result = run_scene(SHADOWED)
    assert (result.grid.occupancy & ~np.isfinite(result.paths.depth_by_channel[0])).any(), "the scene lost its shadow"
    return result


def read_quietly(path):  # type: ignore[no-untyped-def]
    """Read a file with PyVista, failing on any warning (VTK's reader reports a key it cannot parse as one)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return pv.read(path)


def test_every_vti_array_reads_back_with_a_finite_range(shadowed, tmp_path):
    image = read_quietly(write_fields(shadowed, tmp_path / "fields.vti"))
    assert set(image.point_data.keys()) == set(VTI_ARRAYS)
    for name, components in VTI_ARRAYS.items():
        array = image.point_data[name]
        assert (array.shape[1] if array.ndim == 2 else 1) == components, name
        assert np.all(np.isfinite(image.get_data_range(name))), name
        assert not np.isinf(array).any(), name
    assert image.point_data["predecessor"].dtype == np.int32 and image.point_data["seed_index"].dtype == np.int32


def test_empty_and_unreached_voxels_hold_nan_depth_and_no_links(shadowed, tmp_path):
    image = read_quietly(write_fields(shadowed, tmp_path / "fields.vti"))
    depth = image.point_data["optical_depth"]
    occupied = image.point_data["occupancy"] == 1
    unreached = occupied & np.isnan(depth[:, 0])
    assert unreached.any() and np.isnan(depth[~occupied]).all()
    assert np.isfinite(depth[occupied & ~unreached]).all()
    for name in ("predecessor", "seed_index"):
        assert (image.point_data[name][~occupied | unreached] == -1).all(), name
    assert (image.point_data["radiance"][unreached] == 0).all()
    # Every path starts at a seed voxel, which is its own seed and has no predecessor (a seed that another seed's
    # light reaches more strongly belongs to that one's path instead).
    i, j, k = np.unravel_index(shadowed.seeds.voxel_index, shadowed.grid.shape)
    nx, ny, _ = shadowed.grid.shape
    seed_points = set((i + nx * (j + ny * k)).tolist())
    for channel in range(3):
        roots = np.unique(image.point_data["seed_index"][:, channel])[1:]  # without -1
        assert len(roots) and set(roots.tolist()) <= seed_points
        assert (image.point_data["seed_index"][roots, channel] == roots).all()
        assert (image.point_data["predecessor"][roots, channel] == -1).all()


def test_a_light_path_traced_in_the_file_is_the_tools_own(shadowed, tmp_path):
    """Follow ``predecessor`` from a voxel as a ParaView user would: the points are those of trace_path."""
    image = read_quietly(write_fields(shadowed, tmp_path / "fields.vti"))
    predecessor, seed_index = image.point_data["predecessor"], image.point_data["seed_index"]
    reached = np.flatnonzero(np.isfinite(shadowed.paths.depth_by_channel[0]).ravel())
    rng = np.random.default_rng(3)
    for channel in range(3):
        for voxel in rng.choice(reached, 8, replace=False):
            expected = shadowed.grid.centres(trace_path(shadowed.paths, int(voxel), channel=channel))
            point = image.find_closest_point(expected[0])
            traced = [point]
            while predecessor[traced[-1], channel] >= 0:
                traced.append(int(predecessor[traced[-1], channel]))
            np.testing.assert_allclose(image.points[traced], expected, atol=1e-9)
            assert seed_index[point, channel] == traced[-1]


def test_seed_index_is_the_end_of_every_traced_path():
    occupancy = np.zeros((9, 6, 5), bool)
    occupancy[1:8, 1:5, 1:4] = True
    rng = np.random.default_rng(0)
    kappa = rng.uniform(0.5, 2.0, (*occupancy.shape, 2))
    seeds = np.ravel_multi_index(([1, 7, 4], [1, 4, 2], [1, 3, 2]), occupancy.shape)
    paths = shortest_optical_paths(occupancy, kappa, 1.0, seeds, np.array([0.0, 0.3, 1.5]))
    found = path_seed_index(paths).reshape(2, -1)
    for channel in range(2):
        for voxel in range(occupancy.size):
            path = trace_path(paths, voxel, channel=channel)
            assert found[channel, voxel] == (path[-1] if len(path) else -1)


def test_every_vtp_array_reads_back_with_a_finite_range(shadowed, tmp_path):
    surface = read_quietly(write_surface(shadowed, tmp_path / "surface.vtp"))
    assert set(surface.point_data.keys()) == set(VTP_ARRAYS)
    for name, components in VTP_ARRAYS.items():
        assert surface.point_data[name].shape == (surface.n_points, components), name
        assert np.isfinite(surface.point_data[name]).all() and np.all(np.isfinite(surface.get_data_range(name))), name
    np.testing.assert_allclose(surface.point_data["radiance"], shadowed.vertex_radiance)


def test_vertex_depth_and_irradiance_agree_with_the_shading():
    """The lit face's vertices carry their seeds' irradiance, the far face's none; on the lit face, where the voxels
    around a vertex hold nearly the same D, I·exp(−D) is the shading."""
    result = run_scene(SceneSettings(model="box", resolution=12, shadow_map_resolution=96))
    mesh = surface_mesh(result)
    irradiance, depth = mesh.point_data["seed_irradiance"], mesh.point_data["optical_depth"]
    vertices = result.mesh.vertices - result.mesh.vertices.mean(axis=0)
    towards_light = vertices @ np.asarray(result.settings.light.unit_direction)
    lit_side, dark_side = np.isclose(towards_light, towards_light.max()), np.isclose(towards_light, towards_light.min())
    assert (irradiance[lit_side] > 0).all() and (irradiance[dark_side] == 0).all()
    assert (depth[dark_side] > depth[lit_side].max()).all()
    radiance = result.vertex_radiance
    np.testing.assert_allclose(radiance[lit_side], result.settings.light.rgb_intensity * np.exp(-depth[lit_side]),
                               rtol=0.05)
