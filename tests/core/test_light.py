from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_box, load_sphere, load_torus
from sss_core.geometry.voxelize import solid_voxelize
from sss_core.lighting.light import (
    Light,
    bounding_sphere,
    render_shadow_map,
    shadow_map_resolution_for,
)
from sss_core.lighting.seeds import seeds_from_shadow_map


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


def test_direct_irradiance_is_the_cosine_over_distance_squared_and_zero_facing_away():
    points = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    point = Light(kind="point", position=(0.0, 0.0, 4.0), intensity=2.0, colour=(1.0, 0.5, 0.0))
    # Straight below at 4 mm: 2 / 16; 3 mm aside: r = 5, cos = 4/5, so 2 * 0.8 / 25; facing away: 0.
    expected = np.array([2.0 / 16.0, 2.0 * 0.8 / 25.0, 0.0])[:, None] * np.array([1.0, 0.5, 0.0])
    np.testing.assert_allclose(point.direct_irradiance(points, normals), expected, rtol=1e-12, atol=0.0)
    sun = Light(direction=(0.0, 3.0, 4.0), intensity=1.5)  # towards the light, normalized to (0, 0.6, 0.8)
    np.testing.assert_allclose(sun.direct_irradiance(points, normals)[:, 0], [1.2, 1.2, 0.0], rtol=1e-12)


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


LIGHTS = [
    Light(direction=(-1.0, 0.0, 0.0)),
    Light(direction=(0.3, 0.5, -0.8)),
    Light(kind="point", position=(-60.0, 20.0, 30.0)),
]


@pytest.mark.parametrize("light", LIGHTS, ids=["directional-x", "directional-oblique", "point"])
@pytest.mark.parametrize("load", [load_sphere, load_torus, load_box], ids=["sphere", "torus", "box"])
def test_rasterized_map_is_the_first_hit_of_the_same_rays(load, light):
    # Open3D casts the same rays in float32; the raster finds the same first hits in float64.
    mesh = scale_to_mm(load(), size_mm=30.0)
    raster = render_shadow_map(mesh, light, resolution=128)
    rays = render_shadow_map(mesh, light, resolution=128, method="rays")
    culled = render_shadow_map(mesh, light, resolution=128, cull_back_faces=True)
    np.testing.assert_array_equal(culled.data, raster.data)  # a closed mesh is first hit on its front faces
    hit_raster, hit_rays = np.isfinite(raster.distance), np.isfinite(rays.distance)
    assert hit_raster.sum() > 1000
    assert np.count_nonzero(hit_raster != hit_rays) <= 2
    both = hit_raster & hit_rays
    np.testing.assert_allclose(raster.position[both], rays.position[both], atol=2e-3)
    np.testing.assert_allclose(raster.distance[both], rays.distance[both], atol=2e-3)
    # N·L only differs where a pixel centre is on an edge between two faces, within float32 rounding.
    assert np.count_nonzero(np.abs(raster.n_dot_l - rays.n_dot_l) > 1e-4) <= 3
    assert np.isnan(raster.position[~hit_raster]).all() and (raster.n_dot_l[~hit_raster] == 0).all()


def test_rasterized_box_face_has_no_cracks():
    # Face-on, the box's +z face covers every pixel centre of its square once its triangles tile it
    # without gaps along the shared edges (many of which pass through pixel centres here).
    mesh = load_box(size=(2.0, 2.0, 2.0), divisions=8)
    light = Light(direction=(0.0, 0.0, 1.0))
    rsm = render_shadow_map(mesh, light, resolution=64)
    centre, radius = bounding_sphere(mesh)
    pixel = ((np.arange(64) + 0.5) / 64 * 2.0 - 1.0) * radius
    inside = np.abs(pixel) < 1.0
    assert np.array_equal(rsm.lit, np.outer(inside[::-1], inside))
    np.testing.assert_allclose(rsm.n_dot_l[rsm.lit], 1.0, rtol=1e-6)
    np.testing.assert_allclose(rsm.position[rsm.lit][:, 2], 1.0, rtol=1e-6)


def _seeds_by_definition(grid, shadow_map, light):
    """The module doc's rule spelled out per hit: its voxel, else the nearest occupied of the 3×3×3 block."""
    lit = shadow_map.lit
    points = shadow_map.position[lit].astype(np.float64)
    weight = shadow_map.n_dot_l[lit].astype(np.float64)
    if light.kind == "point":
        weight = weight / np.sum((points - np.asarray(light.position)) ** 2, axis=1)
    shape = np.array(grid.shape)
    sums, counts = {}, {}
    for point, w in zip(points, weight, strict=True):
        f = (point - grid.origin) / grid.voxel_size
        ijk = np.clip(np.floor(f + 0.5).astype(np.int64), 1, shape - 2)
        if not grid.occupancy[tuple(ijk)]:
            best, choice = np.inf, None
            for offset in np.ndindex(3, 3, 3):
                candidate = ijk + np.array(offset) - 1
                if grid.occupancy[tuple(candidate)]:
                    d2 = (candidate[0] - f[0]) ** 2 + (candidate[1] - f[1]) ** 2 + (candidate[2] - f[2]) ** 2
                    if d2 < best:
                        best, choice = d2, candidate
            if choice is None:
                continue
            ijk = choice
        linear = int(np.ravel_multi_index(tuple(ijk), grid.shape))
        sums[linear] = sums.get(linear, 0.0) + w
        counts[linear] = counts.get(linear, 0) + 1
    index = np.array(sorted(sums), dtype=np.int64)
    return index, np.array([sums[i] / counts[i] for i in index]), np.array([counts[i] for i in index])


@pytest.mark.parametrize(
    ("model", "resolution", "light"),
    [
        ("sphere", 24, Light(direction=(0.3, 0.5, -0.8))),
        ("torus", 40, Light(kind="point", position=(-60.0, 20.0, 30.0))),
        # The slab's faces lie on voxel boundaries: hits tie between voxels, and the first in order must win.
        ("slab", 40, Light(direction=(0.0, 0.0, 1.0))),
        # More seed voxels than the hash table first holds (512 for a 64² map), so it must grow.
        ("sphere", 96, Light(direction=(-1.0, 0.2, 0.1))),
    ],
)
def test_seeds_are_exactly_the_binning_rule(model, resolution, light):
    from sss_core.geometry.models import load_model

    mesh = scale_to_mm(load_model(model), size_mm=40.0)
    grid = solid_voxelize(mesh, resolution=resolution)
    rsm = render_shadow_map(mesh, light, resolution=64)
    seeds = seeds_from_shadow_map(grid, rsm, light)
    index, factor, hits = _seeds_by_definition(grid, rsm, light)
    np.testing.assert_array_equal(seeds.voxel_index, index)
    np.testing.assert_array_equal(seeds.hits, hits)
    np.testing.assert_allclose(seeds.factor, factor, rtol=1e-14)
    if resolution == 96:
        assert len(seeds) > 512


def test_shadow_map_resolution_follows_the_voxel_size():
    assert shadow_map_resolution_for(50.0 / 128, 33.5) == 544  # 3 · 67 mm / 0.39 mm = 515 → 544
    assert shadow_map_resolution_for(50.0 / 64, 33.5, pixels_per_voxel=2.0) == 192  # 171.5 → 192
    assert shadow_map_resolution_for(1.0, 10.0, pixels_per_voxel=3.0, multiple=1) == 60
    assert shadow_map_resolution_for(10.0, 1.0) == 32  # 0.6, rounded up to a multiple of 32
    assert shadow_map_resolution_for(10.0, 1.0, multiple=1) == 16  # never below 16
    assert shadow_map_resolution_for(1e-4, 100.0) == 8192  # nor above what render_shadow_map takes
    with pytest.raises(SSSInputError, match="voxel size and bounding radius must be positive"):
        shadow_map_resolution_for(0.0, 10.0)


def test_unknown_shadow_map_method_is_refused():
    with pytest.raises(SSSInputError, match="Unknown shadow-map method 'bvh'; use 'raster' or 'rays'"):
        render_shadow_map(load_sphere(), Light(), resolution=16, method="bvh")  # type: ignore[arg-type]


def test_raster_tiles_a_triangulated_square_whose_edges_pass_through_pixel_centres():
    # Vertices on pixel centres: every internal edge and vertex of the 4×4 quads lies on pixel centres. With
    # the tie rule a pixel there belongs to one of its triangles; without it, cracks open along the edges.
    from sss_core.lighting.shadow_raster import _rasterize_nearest

    side = 5
    x, y = np.meshgrid(np.arange(side) * 2.0, np.arange(side) * 2.0, indexing="ij")
    screen = np.stack([x.ravel(), y.ravel()], axis=1) + 1.0  # corners at pixels 1 and 9
    quad = np.arange(side * side).reshape(side, side)
    a, b, c, d = quad[:-1, :-1].ravel(), quad[1:, :-1].ravel(), quad[1:, 1:].ravel(), quad[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)
    nearest = np.full((11, 11), np.inf)
    face_of = np.full((11, 11), -1, dtype=np.int64)
    _rasterize_nearest(screen, np.zeros(len(screen)), faces, np.ones(len(faces), dtype=bool), nearest, face_of)
    covered = face_of >= 0
    # (row, col) = (y, x): the rim belongs to the square on the side the tie rule's (+ε, +ε²) move keeps inside.
    expected = np.zeros((11, 11), dtype=bool)
    expected[1:9, 1:9] = True
    np.testing.assert_array_equal(covered, expected)


def test_a_hit_beside_an_empty_voxel_goes_to_the_nearest_occupied_one_even_across_it():
    # The hit sits just past the centre of empty voxel (4, 4, 4), towards +x +y +z. Of the voxels on that side
    # only the corner (5, 5, 5) is occupied (0.9² · 3 = 2.4 away); the face neighbour behind, (3, 4, 4), is
    # 1.1 away and must win.
    from sss_core.geometry.voxelize import VoxelGrid
    from sss_core.lighting.light import ShadowMap, ShadowMapFrame

    occupancy = np.zeros((9, 9, 9), dtype=bool)
    occupancy[5, 5, 5] = occupancy[3, 4, 4] = True
    grid = VoxelGrid(occupancy, np.zeros(3), 1.0)
    data = np.full((1, 2, 4), np.nan, dtype=np.float32)
    data[0, 0] = (4.1, 4.1, 4.1, 0.5)
    data[0, 1] = (4.4, 4.4, 4.4, 0.25)  # nearer the corner: 0.6² · 3 = 1.08 against 1.4² + 2 · 0.4² = 2.28
    light = Light(direction=(1.0, 0.0, 0.0))
    frame = ShadowMapFrame("directional", np.full(3, 4.0), 8.0, np.array([16.0, 4.0, 4.0]), np.array([0.0, 1.0, 0.0]),
                           np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0]), 8.0, 2)
    seeds = seeds_from_shadow_map(grid, ShadowMap(data, np.ones((1, 2), dtype=np.float32), frame), light)
    np.testing.assert_array_equal(seeds.voxel_index, np.ravel_multi_index(([3, 5], [4, 5], [4, 5]), grid.shape))
    np.testing.assert_allclose(seeds.factor, [0.5, 0.25])


def test_culling_back_faces_shows_the_inside_of_an_open_mesh_differently():
    # Not for open meshes: a box without its lit face shows its inner back wall, which culling removes.
    from sss_core.geometry.mesh import Mesh

    box = load_box(size=(2.0, 2.0, 2.0), divisions=2)
    top = box.face_normals()[:, 2] > 0.5
    open_box = Mesh(box.vertices, box.faces[~top], "open box")
    light = Light(direction=(0.0, 0.0, 1.0))
    seen = render_shadow_map(open_box, light, resolution=32)
    culled = render_shadow_map(open_box, light, resolution=32, cull_back_faces=True)
    assert np.isfinite(seen.distance).sum() > 100 and not seen.lit.any()  # the bottom, seen from inside
    assert not np.isfinite(culled.distance).any()


def test_a_pixel_on_an_unwelded_shared_edge_is_covered():
    # A diagonal through pixel (1, 1) whose edge function, rounded, puts the pixel on the same side of it seen
    # from either end; the two triangles do not share vertex indices, only coordinates.
    from sss_core.lighting.shadow_raster import _rasterize_nearest

    a, b = np.array([1.3036961372355746, 0.8540547880853835]), np.array([0.00618024416917784, 1.4775932818570983])
    across = np.array([b[1] - a[1], a[0] - b[0]])
    screen = np.array([a, b, (a + b) / 2 + 0.8 * across, b, a, (a + b) / 2 - 0.8 * across])
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    nearest = np.full((3, 3), np.inf)
    face_of = np.full((3, 3), -1, dtype=np.int64)
    _rasterize_nearest(np.ascontiguousarray(screen), np.zeros(6), faces, np.ones(2, dtype=bool), nearest, face_of)
    assert face_of[1, 1] >= 0
