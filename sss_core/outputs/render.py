"""Offscreen images of a result with PyVista (no window, no Qt).

The surface is coloured by the method's per-vertex radiance (plus, if asked,
a share of the light's direct term), tone mapped (exposure, sRGB); VTK's own
lighting is off, since the radiance *is* the shading. This is the one offscreen
renderer of the project: ``sss render --out``, ``sss animate``, the
explorer's movie export and its picture where no window can open
(``sss-explorer --output``, which passes its view's camera, reflection and
background) all draw with :class:`FrameRenderer`.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera, default_camera
from sss_core.shading.radiance import tone_map

if TYPE_CHECKING:
    from sss_core.result import SceneResult

BACKGROUND = (0.08, 0.08, 0.1)
#: Exposure in stops either way on the ``sss`` command line: the image is scaled by 2**exposure, and 2**30 is
#: already far beyond use.
MAX_EXPOSURE_STOPS = 30.0
#: Exposure in stops either way that the renderer draws: wider than the command line's, since the explorer's
#: View panel (whose pictures and movies this renderer draws too) reaches +40.
MAX_RENDER_EXPOSURE_STOPS = 40.0
#: Pixels a side of an image.
MIN_IMAGE_SIDE, MAX_IMAGE_SIDE = 16, 8192
#: How the renderer smooths the silhouette's stair steps, and what each choice means (``sss animate --antialias``
#: and the window's movie export read both). ``msaa`` is what every picture had before the choice existed.
ANTIALIAS: dict[str, str] = {
    "fxaa": "a smoothing pass over the finished picture, as the window draws when still; about twice as fast as "
            "msaa on software OpenGL",
    "msaa": "multisampling, PyVista's default (4 samples a pixel on software OpenGL): the smoothest edges, the slowest",
    "none": "no smoothing: stair-stepped edges, the fastest",
}
#: What a picture of :func:`render_image` (``sss render --out``, ``sss-explorer --output``) is drawn with.
IMAGE_ANTIALIAS = "msaa"
#: What a movie (``sss animate``, the window's movie export) is drawn with unless told otherwise: with
#: FXAA drawing keeps up with computing, and its pictures differ from msaa's only at the silhouette.
MOVIE_ANTIALIAS = "fxaa"


#: The variable VTK (9.4 and later) reads to choose its OpenGL window class, and the one chosen where no display is.
VTK_WINDOW_VARIABLE, HEADLESS_VTK_WINDOW = "VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow"


def prefer_headless_opengl() -> None:
    """Where no display is expected, have VTK open its EGL window first instead of trying X.

    On Linux without ``DISPLAY``, VTK tries X, prints ``WARN| bad X server
    connection`` (in raw colour codes) and only then falls back to EGL or
    OSMesa. Naming EGL first, as VTK's ``VTK_DEFAULT_OPENGL_WINDOW`` allows,
    skips the failed try and its line; where EGL cannot start either, VTK
    still falls back to OSMesa and says why. A value the user set is kept,
    and where there is a display (or on Windows and macOS) nothing changes.
    Call it before the first offscreen plotter of a process.

    Examples
    --------
    >>> import os, sys
    >>> from unittest import mock
    >>> from sss_core.outputs.render import VTK_WINDOW_VARIABLE, prefer_headless_opengl
    >>> with mock.patch.object(sys, "platform", "linux"), mock.patch.dict(os.environ, {"DISPLAY": ""}):
    ...     _ = os.environ.pop(VTK_WINDOW_VARIABLE, None)
    ...     prefer_headless_opengl()
    ...     os.environ[VTK_WINDOW_VARIABLE]
    'vtkEGLRenderWindow'
    >>> with mock.patch.object(sys, "platform", "linux"), mock.patch.dict(os.environ, {"DISPLAY": ":1"}):
    ...     _ = os.environ.pop(VTK_WINDOW_VARIABLE, None)
    ...     prefer_headless_opengl()
    ...     VTK_WINDOW_VARIABLE in os.environ
    False
    """
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        os.environ.setdefault(VTK_WINDOW_VARIABLE, HEADLESS_VTK_WINDOW)


def _check_image(width: int, height: int, exposure: float, reflection: float,
                 background: tuple[float, float, float], antialias: str = IMAGE_ANTIALIAS) -> None:
    if antialias not in ANTIALIAS:
        raise SSSInputError(f"The anti-aliasing must be one of {', '.join(ANTIALIAS)}; got {antialias!r}.")
    if not (MIN_IMAGE_SIDE <= width <= MAX_IMAGE_SIDE and MIN_IMAGE_SIDE <= height <= MAX_IMAGE_SIDE):
        raise SSSInputError(
            f"The image size must be {MIN_IMAGE_SIDE} to {MAX_IMAGE_SIDE} pixels a side; got {width}x{height}."
        )
    if not (isinstance(exposure, (int, float)) and math.isfinite(exposure)
            and abs(exposure) <= MAX_RENDER_EXPOSURE_STOPS):
        raise SSSInputError(
            f"The exposure must be a number of stops from -{MAX_RENDER_EXPOSURE_STOPS:g} to "
            f"{MAX_RENDER_EXPOSURE_STOPS:g}; got {exposure}."
        )
    if not (isinstance(reflection, (int, float)) and math.isfinite(reflection) and reflection >= 0.0):
        raise SSSInputError(f"The reflection must be a number from 0 up (the share of the direct light added); "
                            f"got {reflection}.")
    if not (isinstance(background, (tuple, list)) and len(background) == 3
            and all(isinstance(c, (int, float)) and 0.0 <= c <= 1.0 for c in background)):
        raise SSSInputError(f"The background must be three numbers from 0 to 1 (red, green, blue); got {background!r}.")


def shown_colours(result: SceneResult, *, exposure: float = 0.0, reflection: float = 0.0) -> NDArray[np.uint8]:
    """8-bit sRGB per mesh vertex: the method's radiance plus ``reflection`` times the light's direct term, tone mapped.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.outputs.render import shown_colours
    >>> result = run_scene(SceneSettings(model="sphere", resolution=8, shadow_map_resolution=32))
    >>> plain, lit = shown_colours(result), shown_colours(result, reflection=0.5)
    >>> plain.shape == (len(result.mesh.vertices), 3), bool((lit >= plain).all() and (lit > plain).any())
    (True, True)
    """
    linear = result.vertex_radiance
    if reflection > 0.0:
        mesh = result.mesh
        linear = linear + reflection * result.settings.light.direct_irradiance(mesh.vertices, mesh.vertex_normals())
    return tone_map(linear, exposure=exposure)


class FrameRenderer:
    """One offscreen plotter that draws frame after frame of a moving scene, as :func:`render_image` draws one.

    Opening a plotter (an OpenGL context, a window, a renderer) costs far more
    than drawing a frame, so a movie keeps one. The first frame adds the
    surface; each later frame puts its vertices and colours into that same
    surface in place when the triangles are the same (a deformer moves the
    vertices only), and replaces the surface's contents when they are not (the
    blobs merging, a mesh sequence). A frame is the same picture that a new
    plotter gives for it (a test compares them, to one level of 255).
    Use it as a context manager, or call :meth:`close`.

    Parameters
    ----------
    camera : Camera, optional
        The view of every frame; by default each frame is framed on its own
        mesh (:func:`~sss_core.geometry.camera.default_camera`), as :func:`render_image` does.
    width, height : int, default: 800, 600
        Pixels.
    exposure : float, default: 0.0
        Stops.
    reflection : float, default: 0.0
        The share of the light's direct (unshadowed Lambertian) term added to
        the radiance, as the explorer's View panel adds it; 0 shows the method alone.
    background : tuple of float, default: BACKGROUND
        RGB from 0 to 1.
    antialias : {"msaa", "fxaa", "none"}, default: "msaa"
        How silhouettes are smoothed (:data:`ANTIALIAS`). ``msaa`` gives the
        pictures the renderer always gave; ``fxaa`` draws about twice as fast on
        software OpenGL and differs from it only along the silhouette (the movies'
        default, :data:`MOVIE_ANTIALIAS`); ``none`` is faster still.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.outputs.render import FrameRenderer
    >>> result = run_scene(SceneSettings(model="sphere", resolution=8, shadow_map_resolution=32))
    >>> with FrameRenderer(width=32, height=24) as frames:
    ...     images = [frames.render(result) for _ in range(2)]
    >>> images[1].shape, bool((images[0] == images[1]).all())
    ((24, 32, 3), True)
    """

    def __init__(self, *, camera: Camera | None = None, width: int = 800, height: int = 600,
                 exposure: float = 0.0, reflection: float = 0.0,
                 background: tuple[float, float, float] = BACKGROUND, antialias: str = IMAGE_ANTIALIAS) -> None:
        _check_image(width, height, exposure, reflection, background, antialias)
        self.camera = camera
        self.antialias = antialias
        self.width, self.height, self.exposure = width, height, float(exposure)
        self.reflection = float(reflection)
        self.background = (float(background[0]), float(background[1]), float(background[2]))
        self._plotter: Any = None
        self._surface: Any = None  # the PolyData the actor shows: each frame's vertices and colours go into it
        self._actor: Any = None
        self._faces: NDArray[np.int64] | None = None
        self._view_shown: tuple[object, ...] | None = None

    def render(self, result: SceneResult, *, camera: Camera | None = None) -> NDArray[np.uint8]:
        """The ``(height, width, 3)`` sRGB image of one frame's shaded surface.

        ``camera`` replaces the renderer's camera for this frame.
        """
        import pyvista as pv

        from sss_core.outputs.io import surface_mesh

        camera = camera or self.camera or default_camera(result.mesh)
        colour = shown_colours(result, exposure=self.exposure, reflection=self.reflection)
        if self._plotter is None:
            prefer_headless_opengl()
            self._plotter = pv.Plotter(off_screen=True, window_size=[self.width, self.height])
            self._plotter.set_background(self.background)
            if self.antialias != "msaa":  # the theme's msaa is on from the start; the others draw one sample a pixel
                self._plotter.render_window.SetMultiSamples(0)
            if self.antialias == "fxaa":
                # VTK's own switch, not PyVista's enable_anti_aliasing("fxaa"): under EGL (the headless window)
                # that one turns on SSAA instead, which draws far slower than msaa.
                self._plotter.renderer.SetUseFXAA(True)
        if self._surface is None:
            self._surface = surface_mesh(result, radiance_only=True)
            self._surface.point_data["colour"] = colour
            # No smooth shading: with VTK's lighting off, normals change no pixel (a test compares against the
            # smooth-shaded plotter that drew one plotter a frame), and computing them was a third of a frame.
            self._actor = self._plotter.add_mesh(self._surface, scalars="colour", rgb=True, lighting=False,
                                                 smooth_shading=False)
            self._faces = np.array(result.mesh.faces)  # a copy: the next frame's faces are compared with it
            self._cull_hidden_faces(result)
        elif (self._faces is not None and self._surface.n_points == len(result.mesh.vertices)
              and np.array_equal(self._faces, result.mesh.faces)):
            self._surface.points = np.asarray(result.mesh.vertices, dtype=self._surface.points.dtype)
            self._surface.point_data["colour"][:] = colour
            self._surface.Modified()
        else:  # new triangles: the surface takes the new mesh's contents, and the actor keeps showing it
            surface = surface_mesh(result, radiance_only=True)
            surface.point_data["colour"] = colour
            self._surface.copy_from(surface)
            self._faces = np.array(result.mesh.faces)  # a copy: the next frame's faces are compared with it
            self._cull_hidden_faces(result)
        plotter = self._plotter
        # As numbers: a camera may hold arrays, whose == is no yes or no.
        view = tuple(tuple(float(v) for v in vector) for vector in (camera.position, camera.focal_point,
                                                                   camera.view_up)) + (float(camera.view_angle),)
        if view != self._view_shown:
            plotter.camera.position = camera.position
            plotter.camera.focal_point = camera.focal_point
            plotter.camera.up = camera.view_up
            plotter.camera.view_angle = camera.view_angle
            plotter.camera.clipping_range = (1.0, 1e5)
            self._view_shown = view
        # A screenshot renders only a plotter's first picture; later frames must be drawn before they are read.
        plotter.render()
        return np.asarray(plotter.screenshot(return_img=True))[..., :3]

    def _cull_hidden_faces(self, result: SceneResult) -> None:
        # The core's meshes are closed; oriented outwards (a positive signed volume, which a deformer keeps), their
        # back faces lie behind front faces, so not drawing them saves software OpenGL a third to a half of a frame
        # and changes only a few silhouette pixels, by a few levels (where a sample on an edge between a front and a
        # back face falls to the back one). msaa keeps every face, and with them the pictures of earlier versions;
        # a mesh oriented inwards has every face drawn.
        outward = result.mesh.volume() > 0.0
        self._actor.prop.culling = "back" if outward and self.antialias != "msaa" else "none"

    def close(self) -> None:
        """Release the plotter and its OpenGL context; a later :meth:`render` opens a new one."""
        if self._plotter is not None:
            self._plotter.close()
        self._plotter = self._surface = self._faces = self._view_shown = self._actor = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.close()


def render_image(
    result: SceneResult,
    *,
    camera: Camera | None = None,
    width: int = 800,
    height: int = 600,
    exposure: float = 0.0,
    reflection: float = 0.0,
    background: tuple[float, float, float] = BACKGROUND,
) -> NDArray[np.uint8]:
    """An ``(height, width, 3)`` sRGB image of the shaded surface.

    Each call opens and closes its own plotter; to draw frame after frame, keep
    one :class:`FrameRenderer` (whose options these are).

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.outputs.render import render_image
    >>> result = run_scene(SceneSettings(model="sphere", resolution=8, shadow_map_resolution=32))
    >>> image = render_image(result, width=32, height=24)
    >>> image.shape, image.dtype.name
    ((24, 32, 3), 'uint8')
    """
    with FrameRenderer(camera=camera, width=width, height=height, exposure=exposure, reflection=reflection,
                       background=background) as renderer:
        return renderer.render(result)


def render_png(
    result: SceneResult,
    path: str | os.PathLike[str],
    *,
    camera: Camera | None = None,
    width: int = 800,
    height: int = 600,
    exposure: float = 0.0,
    reflection: float = 0.0,
    background: tuple[float, float, float] = BACKGROUND,
) -> Path:
    """Render the shaded surface and save it as a PNG file (atomically: a failed write keeps any earlier file).

    The picture is :func:`render_image`'s (the options are :class:`FrameRenderer`'s).

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.outputs.render import render_png
    >>> result = run_scene(SceneSettings(model="sphere", resolution=8, shadow_map_resolution=32))
    >>> render_png(result, "image.jpg")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The image file 'image.jpg' should end in .png.
    """
    from PIL import Image

    from sss_core.atomic import write_with

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise SSSInputError(f"The image file '{target}' should end in .png.")
    if not (target.parent if str(target.parent) else Path(".")).is_dir():
        raise SSSInputError(f"The folder '{target.parent}' does not exist; create it or choose another path.")
    image = Image.fromarray(render_image(result, camera=camera, width=width, height=height, exposure=exposure,
                                         reflection=reflection, background=background))
    write_with(target, lambda temporary: image.save(temporary, format="PNG"))  # a failed write keeps the old file
    return target
