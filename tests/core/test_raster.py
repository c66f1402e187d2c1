"""The linear ray-cast renderer: silhouettes, interpolation, and refusals."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.geometry.models import load_box, load_sphere
from sss_core.geometry.raster import render_linear_image

RADIUS = 10.0
DISTANCE = 60.0


@pytest.fixture(scope="module")
def sphere():
    return load_sphere(radius=RADIUS, subdivisions=4)


def _camera() -> Camera:
    return Camera(position=(0.0, -DISTANCE, 0.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=30.0)


def test_mask_matches_the_analytic_silhouette_of_a_sphere(sphere):
    camera = _camera()
    width, height = 80, 60
    _, mask = render_linear_image(sphere, np.ones((len(sphere.vertices), 3)), camera, width, height)
    directions = camera.rays(width, height)[..., 3:]
    forward = np.array([0.0, 1.0, 0.0])
    # A ray from distance d misses a sphere of radius r when the sine of its angle to the centre exceeds r / d.
    sine = np.sqrt(np.clip(1.0 - (directions @ forward) ** 2, 0.0, 1.0))
    analytic = sine < RADIUS / DISTANCE
    # The icosphere is inscribed in the true sphere: only pixels within 1% of the rim may disagree.
    clear = np.abs(sine - RADIUS / DISTANCE) > 0.01 * RADIUS / DISTANCE
    assert analytic.sum() > 500
    np.testing.assert_array_equal(mask[clear], analytic[clear])
    assert abs(int(mask.sum()) - int(analytic.sum())) <= 0.03 * analytic.sum()


def test_constant_vertex_radiance_gives_a_constant_image_on_the_mask(sphere):
    rgb = np.array([0.25, 0.5, 2.0])
    image, mask = render_linear_image(sphere, np.tile(rgb, (len(sphere.vertices), 1)), _camera(), 40, 30)
    assert image.shape == (30, 40, 3) and image.dtype == np.float64
    np.testing.assert_allclose(image[mask], np.tile(rgb, (int(mask.sum()), 1)), rtol=1e-6)
    assert np.all(image[~mask] == 0.0)


def test_barycentric_interpolation_reproduces_a_linear_function_on_flat_faces():
    box = load_box(size=(20.0, 20.0, 20.0), divisions=4)
    camera = Camera(position=(7.0, -50.0, 11.0), focal_point=(0.0, 0.0, 0.0), view_angle=40.0)
    # Linear in position, so interpolation over any planar triangle is exact: the pixel equals the value at the hit.
    values = np.column_stack([box.vertices[:, 0], box.vertices[:, 2], np.ones(len(box.vertices))])
    image, mask = render_linear_image(box, values, camera, 48, 36)
    rays = camera.rays(48, 36)
    origins, directions = rays[..., :3][mask], rays[..., 3:][mask]
    # Hits are on the box's faces; find each by intersecting with the slab |x|,|y|,|z| <= 10 (entry distance).
    with np.errstate(divide="ignore"):
        t0 = (-10.0 - origins) / directions
        t1 = (10.0 - origins) / directions
    t_enter = np.max(np.minimum(t0, t1), axis=1)
    hits = origins + t_enter[:, None] * directions
    np.testing.assert_allclose(image[mask][:, 0], hits[:, 0], atol=1e-3)
    np.testing.assert_allclose(image[mask][:, 1], hits[:, 2], atol=1e-3)


def test_one_channel_values_and_bad_input(sphere):
    image, _ = render_linear_image(sphere, np.ones(len(sphere.vertices)), _camera(), 8, 6)
    assert image.shape == (6, 8, 1)
    with pytest.raises(SSSInputError, match="one row per mesh vertex"):
        render_linear_image(sphere, np.ones((3, 3)), _camera(), 8, 6)
    with pytest.raises(SSSInputError, match="width"):
        render_linear_image(sphere, np.ones((len(sphere.vertices), 3)), _camera(), 0, 6)
    with pytest.raises(SSSInputError, match="non-finite"):
        render_linear_image(sphere, np.full((len(sphere.vertices), 3), np.nan), _camera(), 8, 6)
