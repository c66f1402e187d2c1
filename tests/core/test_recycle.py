"""Recycled result arrays: handed out again only when nothing holds them, and the results stay the same."""

from __future__ import annotations

import numpy as np

from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings
from sss_core.shading.spreading import seed_flux, spreading_depth, surface_shell
from sss_core.solver.recycle import Recycler


def test_an_array_or_a_view_of_it_still_held_is_never_handed_out_again():
    recycler, tag = Recycler(keep=3, max_entries=1000), np.zeros(1)
    (first,), _, _ = recycler.take([((10,), np.float64)], tag=tag)
    view = first[2:5]
    del first
    (second,), ready, _ = recycler.take([((10,), np.float64)], tag=tag)
    assert not ready and not np.shares_memory(second, view)
    del view, second
    (third,), ready, _ = recycler.take([((10,), np.float64)], tag=tag)
    assert ready


def test_a_set_larger_than_the_limit_is_never_kept():
    recycler, tag = Recycler(keep=3, max_entries=10), np.zeros(1)
    (big,), ready, _ = recycler.take([((11,), np.float64)], tag=tag)
    del big
    (again,), ready, _ = recycler.take([((11,), np.float64)], tag=tag)
    assert not ready and again.shape == (11,)


def test_the_spreading_field_is_the_same_whether_its_memory_is_new_or_recycled_for_other_voxels():
    scene = run_scene(SceneSettings(model="sphere", resolution=14, shadow_map_resolution=64))
    shell = surface_shell(scene.grid.occupancy)

    def field(voxels):
        return spreading_depth(scene.paths, scene.seeds.voxel_index, scene.seeds.initial_depth, scene.material,
                               eta=1.3,
                               seed_flux=seed_flux(scene.shadow_map, scene.settings.light, scene.seeds.hits),
                               voxel_size=scene.grid.voxel_size, voxels=voxels)

    whole = field(None).copy()
    on_shell = field(shell).copy()  # recycles the first field's memory, made for every occupied voxel
    again = field(shell).copy()     # recycled for the same voxels: only those are cleared
    after = field(None).copy()
    np.testing.assert_array_equal(again, on_shell)
    np.testing.assert_array_equal(after, whole)
    np.testing.assert_array_equal(on_shell.reshape(3, -1)[:, shell], whole.reshape(3, -1)[:, shell])
    rest = np.ones(on_shell.shape[1:], bool).reshape(-1)
    rest[shell] = False
    assert (on_shell.reshape(3, -1)[:, rest] == np.inf).all()
