"""Render a scene to a PNG without Qt or a display (the fallback when no window can open)."""

from __future__ import annotations

import os
from pathlib import Path

from app.state import AppState
from sss_core.pipeline import SceneResult

WINDOW_SIZE = (1024, 768)


def render_scene_png(
    result: SceneResult, path: str | os.PathLike[str], *, exposure: float = 0.0, reflection: float = 0.0,
    window_size: tuple[int, int] = WINDOW_SIZE,
) -> Path:
    """Draw the result exactly as the explorer's 3D view does (same render layer and camera) into ``path``.

    An offscreen PyVista plotter (VTK picks EGL or OSMesa where there is no
    display) drives :class:`app.render.scene.SceneRenderer` without its
    interactive widgets, so the headless picture matches the window.
    """
    import pyvista as pv

    from app.render.scene import SceneRenderer

    path = Path(path)
    state = AppState(result.settings)
    state.view.exposure = exposure
    state.view.reflection = reflection
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        SceneRenderer(plotter, state, interactive=False)
        state.result = result
        plotter.screenshot(str(path))
    finally:
        plotter.close()
    return path
