"""The shadow map's frame and footprints, and the lit samples with the flux they receive.

The flux the samples carry must add up to the light's power through the
object's silhouette, however the map is framed: these tests frame the same
object two ways (the bounding sphere, and a sphere twice as large) and at two
map sizes, so a method that re-derived the pixel footprint from its own idea
of the framing would be off by a factor of four in one of them.
"""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_box, load_sphere
from sss_core.geometry.voxelize import solid_voxelize
from sss_core.lighting.light import Light, bounding_sphere, render_shadow_map
from sss_core.lighting.lit_samples import lit_samples
from sss_core.lighting.seeds import seeds_from_shadow_map

SIDE = 20.0  # mm


@pytest.fixture(scope="module")
def cube():
    return scale_to_mm(load_box(divisions=2), size_mm=SIDE)


def _cube_silhouette(direction):
    # A cube's shadow along unit d covers s² (|dx| + |dy| + |dz|): each visible face projects by its cosine.
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    return SIDE**2 * float(np.abs(d).sum())


@pytest.mark.parametrize("direction", [(0.3, -0.5, 0.8), (0.0, 0.0, 1.0)])
@pytest.mark.parametrize("resolution", [384, 640])
@pytest.mark.parametrize("widen", [1.0, 2.0])
def test_directional_flux_is_intensity_times_the_silhouette_whatever_the_framing(cube, direction, resolution, widen):
    light = Light(direction=direction, intensity=2.0, colour=(1.0, 0.5, 0.25))
    centre, radius = bounding_sphere(cube)
    shadow_map = render_shadow_map(cube, light, resolution=resolution, sphere=(centre + 0.7, widen * radius + 1.3))
    samples = lit_samples(shadow_map, light)
    # Pixel-centre sampling gains or loses at most about a pixel row along the outline: for a square lined up
    # with the pixels (the axis-aligned case) a row per axis, 2 pitch / side; 0.4 to 1.9 % here, while a
    # footprint taken from the wrong framing is off by a factor of four in one of the two framings.
    pitch = 2.0 * shadow_map.frame.scale / resolution
    expected = light.rgb_intensity * _cube_silhouette(direction)
    np.testing.assert_allclose(samples.flux.sum(axis=0), expected, rtol=2.0 * pitch / SIDE)
    assert np.all(samples.footprint == samples.footprint[0])
    np.testing.assert_allclose(samples.towards_light, np.tile(light.unit_direction, (len(samples), 1)))
    assert np.all((samples.cos_theta > 0) & (samples.cos_theta <= 1))
    np.testing.assert_array_equal(shadow_map.position[samples.pixels[:, 0], samples.pixels[:, 1]], samples.positions)


@pytest.mark.parametrize("distance", [15.0, 60.0])
@pytest.mark.parametrize("resolution", [400, 900])
def test_point_light_flux_is_intensity_times_the_solid_angle_of_the_silhouette(cube, distance, resolution):
    # On the axis of a face, the light sees that face only: a square of side s at `distance`, whose solid angle
    # is 4 asin(s² / (s² + 4 D²)).
    light = Light(kind="point", position=(0.0, 0.0, SIDE / 2 + distance), intensity=3.0)
    shadow_map = render_shadow_map(cube, light, resolution=resolution)
    samples = lit_samples(shadow_map, light)
    solid_angle = 4.0 * np.arcsin(SIDE**2 / (SIDE**2 + 4.0 * distance**2))
    # The face is lined up with the pixels: at most a pixel row per axis, in the map's plane at unit distance.
    pitch = 2.0 * shadow_map.frame.scale / resolution
    np.testing.assert_allclose(samples.flux.sum(axis=0), 3.0 * solid_angle, rtol=2.0 * pitch / (SIDE / distance))
    towards = np.asarray(light.position) - samples.positions
    np.testing.assert_allclose(samples.towards_light, towards / np.linalg.norm(towards, axis=1, keepdims=True))


def test_the_footprints_of_a_whole_map_tile_its_square_exactly():
    sphere = load_sphere(radius=5.0)
    n = 37
    rows, cols = np.divmod(np.arange(n * n), n)
    directional = render_shadow_map(sphere, Light(direction=(1.0, 2.0, 3.0)), resolution=n).frame
    assert directional.pixel_footprint(rows, cols).sum() == pytest.approx((2.0 * directional.scale) ** 2, rel=1e-12)
    point = render_shadow_map(sphere, Light(kind="point", position=(3.0, -20.0, 4.0)), resolution=n).frame
    t = point.scale
    footprint = point.pixel_footprint(rows, cols).reshape(n, n)
    assert footprint.sum() == pytest.approx(4.0 * np.arcsin(t * t / (1.0 + t * t)), rel=1e-12)
    # The cone's axis pixel subtends the most; the corners the least (cos³ θ), symmetric about the axis.
    assert footprint[n // 2, n // 2] == footprint.max() and footprint[0, 0] == footprint.min()
    np.testing.assert_allclose(footprint, footprint[::-1, ::-1], rtol=1e-12)
    np.testing.assert_allclose(footprint, footprint.T, rtol=1e-12)


def test_the_frame_records_the_light_the_map_was_traced_from():
    sphere = load_sphere(radius=5.0)
    light = Light(direction=(0.0, -2.0, 0.0))
    frame = render_shadow_map(sphere, light, resolution=16).frame
    centre, radius = bounding_sphere(sphere)
    assert frame.kind == "directional" and frame.resolution == 16
    np.testing.assert_allclose(frame.w, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(frame.eye, centre + 1.5 * radius * np.array([0.0, -1.0, 0.0]))
    assert frame.radius == radius and frame.scale == radius
    assert abs(frame.u @ frame.v) < 1e-12 and abs(frame.u @ frame.w) < 1e-12


@pytest.mark.parametrize(
    "other",
    [Light(direction=(0.0, 0.0, 1.0)), Light(kind="point", position=(0.0, -40.0, 0.0))],
)
def test_a_map_is_refused_for_a_light_it_was_not_traced_from(other):
    sphere = scale_to_mm(load_sphere(), size_mm=10.0)
    light = Light(direction=(0.0, -1.0, 0.0))
    shadow_map = render_shadow_map(sphere, light, resolution=16)
    with pytest.raises(SSSInputError, match="traced from another light than the .* light at .*; trace it again"):
        lit_samples(shadow_map, other)
    with pytest.raises(SSSInputError, match="traced from another light"):
        seeds_from_shadow_map(solid_voxelize(sphere, resolution=8), shadow_map, other)
    # The light's intensity and colour are not part of the map: a brighter light of the same geometry is fine.
    brighter = Light(direction=(0.0, -1.0, 0.0), intensity=4.0)
    np.testing.assert_allclose(lit_samples(shadow_map, brighter).flux, 4.0 * lit_samples(shadow_map, light).flux)


@pytest.mark.parametrize(
    "sphere",
    [(np.zeros(3), 3.0), (np.array([20.0, 0.0, 0.0]), 10.0), (np.array([np.nan, 0.0, 0.0]), 10.0), (np.zeros(3), np.inf)],
)
def test_a_framing_sphere_that_does_not_hold_the_mesh_is_refused(sphere):
    with pytest.raises(SSSInputError, match="must hold the whole mesh"):
        render_shadow_map(load_sphere(radius=5.0), Light(), resolution=16, sphere=sphere)
