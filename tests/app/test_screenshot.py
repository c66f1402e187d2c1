"""The 3D view against a stored image, with a tolerance (fixed scene, colours, camera and view size)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyvista as pv
from PIL import Image

from app.state import direction_from_angles

from .conftest import needs_window

pytestmark = needs_window

BASELINE = Path(__file__).parent / "baseline"
#: pyvista.compare_images error without VTK: per pixel, the absolute differences of R, G and B summed (0 to 765),
#: averaged over the image. A 10-degree change of the light scores about 10; software OpenGL repeats itself exactly.
TOLERANCE = 4.0
VIEW_SIZE = (480, 360)


def check(image: np.ndarray, name: str) -> None:
    """Compare with ``baseline/<name>.png``; ``SSS_UPDATE_BASELINE=1`` stores the image instead (then look at it)."""
    path = BASELINE / f"{name}.png"
    if os.environ.get("SSS_UPDATE_BASELINE"):
        Image.fromarray(image).save(path)
    assert path.exists(), f"No stored image {path}; run with SSS_UPDATE_BASELINE=1 to create it and look at it."
    reference = np.asarray(Image.open(path).convert("RGB"))
    assert reference.shape == image.shape, f"the view is {image.shape[:2]}, the stored image {reference.shape[:2]}"
    error = pv.compare_images(image, reference, use_vtk=False)
    assert error < TOLERANCE, f"the view differs from {path.name} by {error:.2f} (tolerance {TOLERANCE})"


def test_view_matches_the_stored_image(window):
    window.plotter.interactor.setFixedSize(*VIEW_SIZE)
    window.renderer.reset_camera()
    window.state.view.show_light_widget = False
    # Light from the left and a little in front: a gradient across the sphere as seen from the camera.
    window.state.update_light(direction=direction_from_angles(200.0, 20.0))
    window.wait_for_result(30)
    image = window.plotter.screenshot(None, return_img=True)
    assert image.shape[:2] == VIEW_SIZE[::-1]
    # Not a blank frame: the lit sphere is there, brighter on the light's side.
    brightness = image.astype(float).sum(axis=2)
    half = VIEW_SIZE[0] // 2
    assert image.max() > 150 and (brightness > 60).mean() > 0.1
    assert brightness[:, :half].mean() > 1.3 * brightness[:, half:].mean()
    check(image, "sphere_view")
