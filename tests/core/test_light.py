from __future__ import annotations

import numpy as np
import pytest

from sss_core.data import load_sphere, load_torus
from sss_core.errors import SSSInputError
from sss_core.light import Light, render_shadow_map, seeds_from_shadow_map
from sss_core.mesh import scale_to_mm
from sss_core.voxelize import solid_voxelize


@pytest.mark.parametrize("direction", [(1, 0, 0), (0, -1, 0), (0.3, 0.5, -0.8)])
def test_seeds_lie_only_on_surfaces_facing_the_light(direction):
    mesh = scale_to_mm(load_sphere(), size_mm=30.0)
    grid = solid_voxelize(mesh, resolution=32)
    light = Light(direction=direction)
    seeds = seeds_from_shadow_map(grid, render_shadow_map(mesh, light, resolution=256), light)
    centres = grid.centres(seeds.voxel_index)
    outward = centres / np.linalg.norm(centres, axis=1, keepdims=True)
    facing = outward @ light.unit_direction
    # A seed voxel centre sits within a voxel of its lit hit, so its own direction may lean back slightly.
    assert facing.min() > -2 * grid.voxel_size / 15.0
    assert np.mean(facing > 0) > 0.97
    radius = np.linalg.norm(centres, axis=1)
    assert radius.min() > 15.0 - 2 * grid.voxel_size  # surface voxels only
    # The brightest seeds face the light head-on.
    assert facing[np.argmax(seeds.factor)] > 0.9


def test_shadowed_surfaces_get_no_seeds():
    # Seen along x, the near side of the ring hides the far side.
    mesh = scale_to_mm(load_torus(), size_mm=40.0)
    grid = solid_voxelize(mesh, resolution=48)
    light = Light(direction=(-1.0, 0.0, 0.0))
    seeds = seeds_from_shadow_map(grid, render_shadow_map(mesh, light, resolution=256), light)
    centres = grid.centres(seeds.voxel_index)
    hidden = (centres[:, 0] > 5.0) & (np.abs(centres[:, 1]) < 4.0)
    assert len(seeds) > 100
    assert not hidden.any()


def test_point_light_irradiance_falls_with_distance_squared():
    mesh = scale_to_mm(load_sphere(), size_mm=10.0)
    grid = solid_voxelize(mesh, resolution=16)
    near, far = Light(kind="point", position=(0, 0, 50.0)), Light(kind="point", position=(0, 0, 100.0))
    seeds_near = seeds_from_shadow_map(grid, render_shadow_map(mesh, near, resolution=128), near)
    seeds_far = seeds_from_shadow_map(grid, render_shadow_map(mesh, far, resolution=128), far)
    assert seeds_near.factor.max() / seeds_far.factor.max() == pytest.approx((100 - 5) ** 2 / (50 - 5) ** 2, rel=0.05)


def test_shadow_map_has_four_channels_of_position_and_n_dot_l():
    mesh = scale_to_mm(load_sphere(), size_mm=20.0)
    rsm = render_shadow_map(mesh, Light(direction=(0, 0, 1)), resolution=64)
    assert rsm.data.shape == (64, 64, 4)
    lit = rsm.lit
    positions = rsm.position[lit]
    np.testing.assert_allclose(np.linalg.norm(positions, axis=1), 10.0, rtol=0.01)
    # On a sphere lit from +z, N·L is the height of the hit over the radius (up to the facets' tilt).
    np.testing.assert_allclose(rsm.n_dot_l[lit], positions[:, 2] / 10.0, atol=0.05)
    assert abs(np.mean(rsm.n_dot_l[lit] - positions[:, 2] / 10.0)) < 0.005
    assert np.isnan(rsm.position[~lit]).all() or (rsm.n_dot_l[~lit] == 0).all()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"direction": (0, 0, 0)}, "non-zero"),
        ({"intensity": -1.0}, "positive"),
        ({"kind": "spot"}, "Unknown light kind"),
        ({"colour": (0, 0, 0)}, "colour"),
    ],
)
def test_bad_lights_are_refused(kwargs, message):
    with pytest.raises(SSSInputError, match=message):
        Light(**kwargs)


def test_point_light_inside_the_object_is_refused():
    mesh = scale_to_mm(load_sphere(), size_mm=20.0)
    with pytest.raises(SSSInputError, match="inside the object"):
        render_shadow_map(mesh, Light(kind="point", position=(0, 0, 1.0)))
