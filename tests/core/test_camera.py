"""Camera: the one camera representation; its dict form is validated as a whole."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera, framing


def test_a_camera_round_trips_through_its_dict():
    camera = Camera((1.0, -90.0, 5.0), (0.0, 0.0, 2.0), (0.0, 0.0, 1.0), 25.0)
    assert Camera.from_dict(camera.to_dict()) == camera


@pytest.mark.parametrize("data, words", [
    ([0, 0, 1], "must be a table"),
    ({"position": [0, -1, 0]}, "has no focal_point"),
    ({"position": [0, -1], "focal_point": [0, 0, 0]}, "position must be three numbers"),
    ({"position": "0,-1,0", "focal_point": [0, 0, 0]}, "position must be three numbers"),
    ({"position": [0, "a", 0], "focal_point": [0, 0, 0]}, "three finite numbers"),
    ({"position": [0, float("nan"), 0], "focal_point": [0, 0, 0]}, "three finite numbers"),
    ({"position": [0, -1, 0], "focal_point": [0, 0, 0], "view_angle": "wide"}, "view_angle must be a number"),
    ({"position": [0, -1, 0], "focal_point": [0, 0, 0], "view_angle": 400}, "1 to 170 degrees"),
    ({"position": [0, 0, 0], "focal_point": [0, 0, 0]}, "finite and different"),
    ({"position": [0, -1, 0], "focal_point": [0, 0, 0], "zoom": 2}, "unknown keys: zoom"),
])
def test_a_malformed_camera_is_one_sentence(data, words):
    with pytest.raises(SSSInputError, match=words):
        Camera.from_dict(data, what="camera")


def test_framing_holds_the_bounding_sphere_and_refuses_a_bad_zoom():
    lower, upper = np.array([-5.0, -5.0, -5.0]), np.array([5.0, 5.0, 5.0])
    camera = framing(lower, upper, azimuth=30.0, elevation=10.0, view_angle=30.0)
    distance = np.linalg.norm(np.subtract(camera.position, camera.focal_point))
    assert np.isclose(distance * np.sin(np.radians(15.0)), np.linalg.norm(upper - lower) / 2)
    top = framing(lower, upper, elevation=90.0)  # straight down: view_up cannot be z
    assert np.isfinite(top.frame()[1]).all()
    for zoom in (-1.0, 0.0, float("nan")):
        with pytest.raises(SSSInputError, match="zoom must be a positive number"):
            framing(lower, upper, zoom=zoom)


def test_project_is_the_inverse_of_rays():
    camera = Camera((10.0, -80.0, 15.0), (1.0, 2.0, 3.0), (0.0, 0.0, 1.0), 35.0)
    width, height = 7, 5
    rays = camera.rays(width, height)
    points = rays[..., :3] + 42.0 * rays[..., 3:]  # a point on every pixel's central ray
    row, col, depth, inside = camera.project(points.reshape(-1, 3), width, height)
    rows, cols = np.mgrid[0:height, 0:width]
    assert inside.all() and np.all(depth > 0)
    assert np.array_equal(row, rows.ravel()) and np.array_equal(col, cols.ravel())
    behind = camera.project(np.array([camera.position]) * 2.0 - np.array([camera.focal_point]), width, height)[3]
    assert not behind[0]
