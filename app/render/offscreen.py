"""Render a scene to a PNG without Qt or a display (the fallback when no window can open)."""

from __future__ import annotations

import os
from pathlib import Path

from app.state import AppState
from sss_core.atomic import write_with
from sss_core.geometry.camera import Camera
from sss_core.outputs.render import prefer_headless_opengl
from sss_core.pipeline import SceneResult

WINDOW_SIZE = (1024, 768)


def render_scene_png(
    result: SceneResult, path: str | os.PathLike[str], *, exposure: float = 0.0, reflection: float = 0.0,
    window_size: tuple[int, int] = WINDOW_SIZE, camera: Camera | None = None,
) -> Path:
    """Draw the result exactly as the explorer's 3D view does (same render layer and camera) into ``path``.

    An offscreen PyVista plotter (VTK picks EGL or OSMesa where there is no
    display) drives :class:`app.render.scene.SceneRenderer` without its
    interactive widgets, so the headless picture matches the window. ``camera``
    (a session's, say) replaces the view's first framing. The PNG is written
    atomically: a failure leaves any earlier file at ``path`` as it was.
    """
    import pyvista as pv

    from app.render.scene import SceneRenderer

    path = Path(path)
    state = AppState(result.settings)
    state.view.exposure = exposure
    state.view.reflection = reflection
    prefer_headless_opengl()  # no X to try where no window could open: no 'bad X server connection' line
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        renderer = SceneRenderer(plotter, state, interactive=False)
        state.result = result
        renderer.apply_camera(camera)
        write_with(path, lambda temporary: plotter.screenshot(str(temporary)))
    finally:
        plotter.close()
    return path
