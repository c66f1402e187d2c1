"""The explorer's picture without Qt or a display (the fallback when no window can open).

The core's offscreen renderer (:func:`sss_core.outputs.render.render_image`,
the one ``sss render --out`` draws with) given what only the explorer knows:
its first framing (:func:`app.render.view_camera.initial_camera`) or a
session's camera, the View panel's exposure and reflection, the window's
background and size. What the window shows only for a person at it (the
light handle and its ray, the first-start hint, the axes) is left out, and
the surface is drawn with every triangle (the window decimates it to draw
faster while the light is dragged).
"""

from __future__ import annotations

import os
from pathlib import Path

from app.render.style import BACKGROUND
from app.render.view_camera import initial_camera
from sss_core.atomic import write_with
from sss_core.geometry.camera import Camera
from sss_core.result import SceneResult

WINDOW_SIZE = (1024, 768)


def render_scene_png(
    result: SceneResult, path: str | os.PathLike[str], *, exposure: float = 0.0, reflection: float = 0.0,
    window_size: tuple[int, int] = WINDOW_SIZE, camera: Camera | None = None,
) -> Path:
    """Draw the result as the explorer's 3D view first shows it into ``path`` (any suffix of
    :data:`app.pictures.PICTURE_SUFFIXES`; the format follows it).

    ``camera`` (a session's, say) replaces the view's first framing. The
    picture is written atomically: a failure leaves any earlier file at
    ``path`` as it was.
    """
    from PIL import Image

    from sss_core.outputs.render import render_image

    width, height = window_size
    camera = camera or initial_camera(*result.mesh.bounds)
    image = Image.fromarray(render_image(result, camera=camera, width=width, height=height, exposure=exposure,
                                         reflection=reflection, background=BACKGROUND))
    path = Path(path)
    write_with(path, lambda temporary: image.save(temporary))  # Pillow picks the format by the (kept) suffix
    return path
