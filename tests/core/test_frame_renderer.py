"""One offscreen plotter for frame after frame: the same pictures as a new plotter per frame."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.outputs.io import surface_mesh
from sss_core.outputs.render import BACKGROUND, FrameRenderer, prefer_headless_opengl, render_image
from sss_core.pipeline import Pipeline, run_scene
from sss_core.scenes.animation import Animation, AnimationSpec, update_frame
from sss_core.settings import SceneSettings
from sss_core.shading.radiance import tone_map

SMALL = SceneSettings(resolution=12, shadow_map_resolution=48)
WIDTH, HEIGHT = 96, 72


def _frames(spec: AnimationSpec):
    settings = replace(SMALL, model=spec.model if spec.kind == "deform" else spec.kind)
    animation = Animation.from_settings(spec, settings)
    pipeline = Pipeline()
    results = [update_frame(pipeline, settings, animation.frame(index)) for index in range(animation.n_frames)]
    return results, default_camera(animation.framing_box())


def _one_plotter_a_frame(result, camera, *, exposure: float, reflection: float = 0.0,
                         background=BACKGROUND) -> np.ndarray:
    """The picture as ``render_image`` drew it before FrameRenderer: a new smooth-shaded plotter for each frame
    (with the explorer's reflection, as its View panel adds it: the light's direct term at the vertex normals)."""
    import pyvista as pv

    surface = surface_mesh(result, radiance_only=True)
    direct = result.settings.light.direct_irradiance(result.mesh.vertices, result.mesh.vertex_normals())
    surface.point_data["colour"] = tone_map(result.vertex_radiance + reflection * direct, exposure=exposure)
    prefer_headless_opengl()
    plotter = pv.Plotter(off_screen=True, window_size=[WIDTH, HEIGHT])
    try:
        plotter.set_background(background)
        plotter.add_mesh(surface, scalars="colour", rgb=True, lighting=False, smooth_shading=True)
        plotter.camera.position = camera.position
        plotter.camera.focal_point = camera.focal_point
        plotter.camera.up = camera.view_up
        plotter.camera.view_angle = camera.view_angle
        plotter.camera.clipping_range = (1.0, 1e5)
        return np.asarray(plotter.screenshot(return_img=True))[..., :3]
    finally:
        plotter.close()


def _same_mesh(first, second) -> bool:
    return first.mesh.vertices.shape == second.mesh.vertices.shape and np.array_equal(first.mesh.vertices,
                                                                                      second.mesh.vertices)


def _largest_difference(first: np.ndarray, second: np.ndarray) -> int:
    return int(np.abs(first.astype(np.int16) - second.astype(np.int16)).max())


@pytest.mark.parametrize("spec", [
    AnimationSpec(kind="deform", model="bunny", deformer="twist", amplitude=0.8, n_frames=4),
    AnimationSpec(kind="blobs", n_frames=5),
], ids=["twist", "blobs"])
def test_persistent_frames_equal_a_new_plotter_per_frame(spec):
    results, camera = _frames(spec)
    if spec.kind == "blobs":  # the blobs' triangles change: the renderer must rebuild its surface, not move it
        assert len({len(result.mesh.faces) for result in results}) > 1
    else:
        assert all(np.array_equal(result.mesh.faces, results[0].mesh.faces) for result in results)
    with FrameRenderer(camera=camera, width=WIDTH, height=HEIGHT, exposure=0.5, antialias="msaa") as renderer:
        persistent = [renderer.render(result) for result in results]
    old = [_one_plotter_a_frame(result, camera, exposure=0.5) for result in results]
    fresh = [render_image(result, camera=camera, width=WIDTH, height=HEIGHT, exposure=0.5) for result in results]
    for index, (kept, before, new) in enumerate(zip(persistent, old, fresh, strict=True)):
        assert kept.shape == (HEIGHT, WIDTH, 3) and kept.dtype == np.uint8
        assert _largest_difference(kept, before) <= 1, f"frame {index}: the persistent renderer against the old path"
        assert _largest_difference(new, before) <= 1, f"frame {index}: render_image against the old path"
    # A frame whose mesh moved looks different from the one before, so a renderer stuck on an earlier frame fails.
    moved = [index for index in range(1, len(results)) if not _same_mesh(results[index - 1], results[index])]
    assert len(moved) >= 2
    assert all(_largest_difference(persistent[index - 1], persistent[index]) > 10 for index in moved)


def test_a_closed_renderer_opens_again_and_bad_sizes_are_refused():
    results, camera = _frames(AnimationSpec(kind="deform", model="bunny", deformer="bend", n_frames=2))
    renderer = FrameRenderer(camera=camera, width=WIDTH, height=HEIGHT)
    first = renderer.render(results[0])
    renderer.close()
    assert _largest_difference(renderer.render(results[0]), first) <= 1
    renderer.close()
    with FrameRenderer(width=WIDTH, height=HEIGHT) as framed_on_each_mesh:  # no camera: each frame frames its mesh
        for result in results:
            assert _largest_difference(framed_on_each_mesh.render(result),
                                       _one_plotter_a_frame(result, default_camera(result.mesh), exposure=0.0)) <= 1
    with pytest.raises(SSSInputError, match="image size must be 16 to 8192 pixels a side; got 8x480"):
        FrameRenderer(width=8, height=480)
    with pytest.raises(SSSInputError, match="exposure must be a number of stops"):
        FrameRenderer(exposure=float("nan"))
    with pytest.raises(SSSInputError, match="exposure must be a number of stops from -40 to 40; got 41"):
        FrameRenderer(exposure=41.0)
    with pytest.raises(SSSInputError, match="reflection must be a number from 0 up"):
        FrameRenderer(reflection=-0.1)
    with pytest.raises(SSSInputError, match="background must be three numbers from 0 to 1"):
        FrameRenderer(background=(0.0, 0.0, 2.0))
    with pytest.raises(SSSInputError, match="anti-aliasing must be one of fxaa, msaa, none; got 'ssaa'"):
        FrameRenderer(antialias="ssaa")


def test_reflection_and_background_are_drawn_as_asked():
    result = run_scene(SMALL)
    camera = default_camera(result.mesh)
    dark = (0.3, 0.0, 0.2)
    asked = render_image(result, camera=camera, width=WIDTH, height=HEIGHT, exposure=-0.5, reflection=0.4,
                         background=dark)
    expected = _one_plotter_a_frame(result, camera, exposure=-0.5, reflection=0.4, background=dark)
    assert _largest_difference(asked, expected) <= 1
    assert tuple(asked[0, 0]) == tuple(round(255 * c) for c in dark)
    # The direct term shows: what faces the light is brighter than without it, by far more than rounding.
    plain = render_image(result, camera=camera, width=WIDTH, height=HEIGHT, exposure=-0.5, background=dark)
    brighter = asked.astype(int).sum(axis=2) > plain.astype(int).sum(axis=2) + 15
    assert brighter.sum() >= 50, f"{brighter.sum()} pixels brighter with the direct term"


def test_fxaa_and_no_antialiasing_differ_from_msaa_only_along_edges():
    """The movies' default (FXAA) and ``none`` against the pictures of earlier versions (MSAA).

    The edges are where multisampling changes a pixel (against ``none``: the silhouette, and where one part of
    the bunny hides another), widened by 2 pixels, since FXAA blends a pixel with its neighbours. Away from
    them at most 0.5 % of the pixels may differ by more than 1 level of 255 (FXAA also softens a steep change
    of colour) and none by more than 32; along them FXAA must come closer to MSAA than no smoothing does.
    """
    from scipy import ndimage

    results, camera = _frames(AnimationSpec(kind="deform", model="bunny", deformer="twist", amplitude=0.8, n_frames=2))
    pictures = {}
    for antialias in ("msaa", "fxaa", "none"):
        with FrameRenderer(camera=camera, width=WIDTH, height=HEIGHT, exposure=0.5, antialias=antialias) as renderer:
            pictures[antialias] = [renderer.render(result).astype(np.int16) for result in results]
    for index, (msaa, fxaa, none) in enumerate(zip(pictures["msaa"], pictures["fxaa"], pictures["none"], strict=True)):
        unsmoothed = np.abs(none - msaa).max(axis=2)
        edges = ndimage.binary_dilation(unsmoothed > 1, iterations=2)
        assert 100 <= edges.sum() <= 0.3 * edges.size, f"frame {index}: {edges.sum()} edge pixels"
        smoothed = np.abs(fxaa - msaa).max(axis=2)
        away = smoothed[~edges]
        assert (away > 1).mean() <= 0.005 and away.max() <= 32, (
            f"frame {index}: {(away > 1).sum()} pixels away from edges differ, by up to {away.max()}")
        assert smoothed[edges].mean() < unsmoothed[edges].mean(), f"frame {index}: FXAA smooths no edge"
        assert (np.abs(fxaa - none).max(axis=2) > 10).sum() >= 20, f"frame {index}: FXAA changed nothing"
