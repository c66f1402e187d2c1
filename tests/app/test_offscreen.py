"""The explorer's picture without a window is the core's offscreen renderer given the view's camera and colours."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from app.render.offscreen import render_scene_png
from app.render.style import BACKGROUND
from app.render.view_camera import initial_camera
from sss_core.geometry.camera import Camera
from sss_core.outputs.render import BACKGROUND as CORE_BACKGROUND
from sss_core.outputs.render import FrameRenderer, prefer_headless_opengl, render_png
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings

WIDTH, HEIGHT = 96, 72


@pytest.fixture(scope="module")
def result():  # type: ignore[no-untyped-def]
    return run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=48))


def _read(path) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.asarray(Image.open(path).convert("RGB")).astype(np.int16)


def _largest_difference(first: np.ndarray, second: np.ndarray) -> int:
    return int(np.abs(first.astype(np.int16) - second.astype(np.int16)).max())


def _eight_bit(colour: tuple[float, float, float]) -> tuple[int, ...]:
    return tuple(round(255 * c) for c in colour)


def test_the_headless_picture_is_a_frame_of_the_core_renderer_and_agrees_with_sss_render(result, tmp_path):
    picture = _read(render_scene_png(result, tmp_path / "explorer.png", exposure=-0.5, reflection=0.3,
                                     window_size=(WIDTH, HEIGHT)))
    camera = initial_camera(*result.mesh.bounds)  # the view's first framing
    with FrameRenderer(camera=camera, width=WIDTH, height=HEIGHT, exposure=-0.5, reflection=0.3,
                       background=BACKGROUND) as frames:
        assert _largest_difference(picture, frames.render(result)) <= 1
    # sss render --out draws the same object from the same camera, on the core's own background.
    core = _read(render_png(result, tmp_path / "core.png", camera=camera, width=WIDTH, height=HEIGHT, exposure=-0.5,
                            reflection=0.3))
    assert tuple(picture[0, 0]) == _eight_bit(BACKGROUND) != tuple(core[0, 0]) == _eight_bit(CORE_BACKGROUND)
    on_object = (picture != picture[0, 0]).any(axis=2) & (core != core[0, 0]).any(axis=2)
    inside = on_object.copy()  # pixels whose four neighbours are on the object too (no background blended in)
    inside[1:-1, 1:-1] &= on_object[:-2, 1:-1] & on_object[2:, 1:-1] & on_object[1:-1, :-2] & on_object[1:-1, 2:]
    assert inside.sum() > 0.1 * WIDTH * HEIGHT
    assert int(np.abs(picture - core).max(axis=2)[inside].max()) <= 1
    # The view's reflection is drawn: without it what faces the light is darker.
    plain = _read(render_scene_png(result, tmp_path / "plain.png", exposure=-0.5, window_size=(WIDTH, HEIGHT)))
    brighter = picture.sum(axis=2) > plain.sum(axis=2) + 15
    assert brighter.sum() >= 20, f"{brighter.sum()} pixels brighter with the direct term"


def test_the_headless_picture_is_what_the_views_render_tier_draws(result, tmp_path, monkeypatch):
    """The explorer's own render tier, on an offscreen plotter, as the headless picture was drawn before (and as
    notebooks still draw): the same picture where the view shows every triangle (the window decimates large
    meshes to draw faster; the picture does not)."""
    import pyvista as pv

    from app.render import surface_mesh
    from app.render.scene import SceneRenderer
    from app.state import AppState

    monkeypatch.setattr(surface_mesh, "MAX_DISPLAY_TRIANGLES", 10 * len(result.mesh.faces))
    state = AppState(result.settings)
    state.view.exposure, state.view.reflection = 0.25, 0.5
    prefer_headless_opengl()
    plotter = pv.Plotter(off_screen=True, window_size=[WIDTH, HEIGHT])
    try:
        SceneRenderer(plotter, state, interactive=False)
        state.result = result
        view = np.asarray(plotter.screenshot(return_img=True))[..., :3]
    finally:
        plotter.close()
    picture = _read(render_scene_png(result, tmp_path / "explorer.png", exposure=0.25, reflection=0.5,
                                     window_size=(WIDTH, HEIGHT)))
    difference = np.abs(picture - view.astype(np.int16)).max(axis=2)
    # Where a surface passes behind another, a pixel or two may take the other one (each fits its own depth range).
    assert (difference > 1).sum() <= 2, f"{(difference > 1).sum()} pixels differ by more than one level"
    assert (view != view[0, 0]).any(axis=2).mean() > 0.1  # the sphere is there


def test_a_sessions_camera_and_another_picture_format(result, tmp_path):
    framed = _read(render_scene_png(result, tmp_path / "framed.png", window_size=(WIDTH, HEIGHT)))
    first = initial_camera(*result.mesh.bounds)
    above = Camera(position=(0.0, 0.0, 150.0), focal_point=first.focal_point, view_up=(0.0, 1.0, 0.0))
    path = render_scene_png(result, tmp_path / "above.jpg", window_size=(WIDTH, HEIGHT), camera=above)
    with Image.open(path) as image:
        assert image.format == "JPEG" and image.size == (WIDTH, HEIGHT)
    with FrameRenderer(camera=above, width=WIDTH, height=HEIGHT, background=BACKGROUND) as frames:
        expected = frames.render(result)
    assert np.abs(_read(path) - expected.astype(np.int16)).mean() < 2.0  # JPEG's loss, not another view
    assert np.abs(_read(path) - framed).mean() > 5.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["above.jpg", "framed.png"]  # no temporary file left
