"""The light handle: a sphere the person drags to aim the light (or place a point light), and its ray.

The handle lies out along the light's direction from the object's centre. It
must stay where a person can grab it, whatever the light and the camera (a
light at azimuth 180°, a session reopened with another camera): it is pulled
in along that direction until it is inside the view (:func:`handle_position`),
and when the light is behind the object, where the object would hide it, it
goes to the view-facing side, mirrored through the plane through the centre
facing the camera. A drag that starts on a mirrored handle mirrors back, so
the light stays behind the object and follows the hand.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render.style import DRAG_REDRAW_S, LIGHT_HANDLE_COLOUR, LIGHT_RAY_COLOUR
from app.render.view_camera import camera_of, viewport_size
from app.state import AppState
from sss_core.geometry.camera import Camera
from sss_core.result import SceneResult

#: The handle's distance from the centre, in bounding-box diagonals, when nothing pulls it in.
HANDLE_REACH = 0.9
#: The handle stays within this fraction of the view's half-width and half-height.
VIEW_MARGIN = 0.85
#: Steps tried from the full reach in towards the centre.
REACH_STEPS = 48


def _in_view(points: NDArray[np.float64], camera: Camera, size: tuple[int, int], margin: float) -> NDArray[np.bool_]:
    """Which of ``(n, 3)`` points the camera sees within ``margin`` of the view's half-width and half-height."""
    width, height = size
    row, col, _, inside = camera.project(points, width, height)
    # Pixel centres, relative to the view's centre as fractions of its half-size.
    x = np.abs((col + 0.5) / width * 2.0 - 1.0)
    y = np.abs((row + 0.5) / height * 2.0 - 1.0)
    return inside & (x <= margin) & (y <= margin)


def _hidden(point: NDArray[np.float64], centre: NDArray[np.float64], radius: float, camera: Camera) -> bool:
    """True when the point lies beyond the object's centre and within its bounding sphere's outline on screen."""
    eye = np.asarray(camera.position, float)
    to_centre, to_point = centre - eye, point - eye
    distance = float(np.linalg.norm(to_centre))
    if distance <= radius or float((point - centre) @ to_centre) <= 0.0:
        return False  # the camera is inside the sphere, or the point is on the camera's side of the centre
    cosine = float(to_centre @ to_point) / (distance * float(np.linalg.norm(to_point)))
    return bool(np.arccos(np.clip(cosine, -1.0, 1.0)) < np.arcsin(min(radius / distance, 1.0)))


def mirror(direction: NDArray[np.float64], towards_camera: NDArray[np.float64]) -> NDArray[np.float64]:
    """``direction`` reflected through the plane whose normal is ``towards_camera`` (a unit vector)."""
    return direction - 2.0 * float(direction @ towards_camera) * towards_camera


def handle_position(
    centre: NDArray[np.floating], direction: NDArray[np.floating], *, reach: float, radius: float, camera: Camera,
    size: tuple[int, int] = (400, 400), margin: float = VIEW_MARGIN,
) -> tuple[NDArray[np.float64], bool]:
    """Where the handle of a directional light goes, and whether it is mirrored to the view-facing side.

    Parameters
    ----------
    centre : array of 3 floats
        The object's centre (mm).
    direction : array of 3 floats
        Towards the light.
    reach : float
        The handle's largest distance from the centre (mm).
    radius : float
        The radius (mm) of the smallest sphere about ``centre`` that holds the object: the handle counts as
        hidden when it lies beyond the centre within that sphere's outline on screen.
    camera : Camera
    size : tuple of int, default: (400, 400)
        The view's width and height in pixels.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.visuals.light_handle import handle_position
    >>> from sss_core.geometry.camera import Camera
    >>> camera = Camera(position=(0.0, -40.0, 0.0))
    >>> point, mirrored = handle_position(np.zeros(3), np.array([-1.0, 0.0, 0.0]), reach=45.0, radius=10.0,
    ...                                   camera=camera)
    >>> bool(point[0] < 0), bool(abs(point[0]) < 45.0), mirrored  # pulled in from the side into the view
    (True, True, False)
    >>> point, mirrored = handle_position(np.zeros(3), np.array([0.1, 1.0, 0.0]), reach=45.0, radius=10.0,
    ...                                   camera=camera)
    >>> bool(point[1] < 0), mirrored  # behind the object: on the camera's side instead
    (True, True)
    """
    centre = np.asarray(centre, dtype=np.float64)
    unit = np.asarray(direction, dtype=np.float64)
    unit = unit / np.linalg.norm(unit)
    towards_camera = np.asarray(camera.position, float) - centre
    towards_camera /= max(float(np.linalg.norm(towards_camera)), 1e-12)

    reaches = np.linspace(reach, 0.0, REACH_STEPS, endpoint=False)

    def along(d: NDArray[np.float64]) -> NDArray[np.float64]:
        points = centre + reaches[:, None] * d
        inside = np.flatnonzero(_in_view(points, camera, size, margin))
        # The farthest point in view; where even the centre is out of view (the person panned away), the full reach.
        return points[inside[0]] if len(inside) else points[0]

    point = along(unit)
    if _hidden(point, centre, radius, camera):
        return along(mirror(unit, towards_camera)), True
    return point, False


class LightHandleVisual:
    """The handle and the ray from it to the object; dragging the handle aims the light.

    Parameters
    ----------
    plotter : pyvista.Plotter
    state : AppState
    interactive : bool
        Without it (offscreen pictures) there is neither handle nor ray.
    """

    def __init__(self, plotter: Any, state: AppState, *, interactive: bool) -> None:
        self.plotter = plotter
        self.state = state
        self.interactive = interactive
        self.widget: Any = None
        self._line: pv.PolyData | None = None
        #: Whether the handle shows the light mirrored to the view-facing side, and that side's normal.
        self.mirrored = False
        self._towards_camera = np.array([0.0, -1.0, 0.0])
        self._placing = False
        self._radius_of: tuple[int, float] | None = None
        #: What the handle was last placed for (result, light, camera, view size): the camera changes many times a frame.
        self._placed_for: tuple[Any, ...] | None = None

    # -- where ---------------------------------------------------------------------------------------------------
    @staticmethod
    def anchor(result: SceneResult) -> tuple[NDArray[np.float64], float]:
        """The object's centre and its bounding-box diagonal (mm)."""
        lower, upper = result.mesh.bounds
        return (lower + upper) / 2.0, float(np.linalg.norm(upper - lower))

    def position_for(self, result: SceneResult) -> NDArray[np.float64]:
        """Where the handle goes for the current light and camera (and whether it is mirrored, in ``mirrored``)."""
        light = self.state.settings.light
        if light.kind == "point":
            self.mirrored = False
            return np.asarray(light.position, dtype=np.float64)
        centre, diagonal = self.anchor(result)
        camera = camera_of(self.plotter)
        point, self.mirrored = handle_position(centre, light.unit_direction, reach=diagonal * HANDLE_REACH,
                                               radius=self._radius(result, centre), camera=camera,
                                               size=viewport_size(self.plotter))
        towards = np.asarray(camera.position, float) - centre
        self._towards_camera = towards / max(float(np.linalg.norm(towards)), 1e-12)
        return point

    def _radius(self, result: SceneResult, centre: NDArray[np.float64]) -> float:
        """The object's largest distance from ``centre`` (once per mesh)."""
        if self._radius_of is None or self._radius_of[0] != id(result.mesh):
            vertices = np.asarray(result.mesh.vertices, dtype=np.float64)
            self._radius_of = (id(result.mesh), float(np.sqrt(np.max(np.sum((vertices - centre) ** 2, axis=1)))))
        return self._radius_of[1]

    def centre(self) -> NDArray[np.float64] | None:
        """The handle's centre now (None without a handle)."""
        return None if self.widget is None else np.asarray(self.widget.GetCenter(), dtype=np.float64)

    # -- showing -------------------------------------------------------------------------------------------------
    def update(self, result: SceneResult) -> None:
        """Place the ray and the handle for a new result (the handle stays under the hand while dragging)."""
        if not self.interactive:
            return
        position = self.position_for(result) if not self.state.dragging else self.centre()
        if position is None:
            position = self.position_for(result)
        self._update_ray(result)
        if self.widget is None:
            self._add_widget(result, position)
        elif not self.state.dragging:
            self.widget.SetCenter(*position)
        self._placed_for = None  # a new result: the next camera change places it again

    def place(self) -> None:
        """Put the handle where it belongs for the current light and camera (not while it is being dragged)."""
        result = self.state.result
        if result is None or self.widget is None or self.state.dragging or self._placing:
            return
        camera = self.plotter.camera
        key = (id(result), self.state.settings.light, camera.position, camera.focal_point, camera.up,
               camera.view_angle, viewport_size(self.plotter))
        if key == self._placed_for:
            return
        self._placing = True  # moving the handle never moves the camera, but guard against a callback loop anyway
        try:
            self.widget.SetCenter(*self.position_for(result))
            self._placed_for = key
        finally:
            self._placing = False

    def _update_ray(self, result: SceneResult) -> None:
        centre, diagonal = self.anchor(result)
        light = self.state.settings.light
        # The ray shows where the light really is, also while the handle is mirrored to the near side.
        start = np.asarray(light.position, float) if light.kind == "point" else (
            centre + light.unit_direction * diagonal * HANDLE_REACH)
        if self._line is None:
            self._line = pv.Line(start, centre)
            self.plotter.add_mesh(
                self._line, color=LIGHT_RAY_COLOUR, line_width=2, name="light-ray",
                render=False, reset_camera=False, pickable=False, lighting=False,
            )
            self.plotter.actors["light-ray"].SetVisibility(self.state.view.show_light_widget)
        else:  # in place: a new line source for every result of a drag cost a millisecond of the GUI thread each
            self._line.points[0] = start
            self._line.points[1] = centre
            self._line.GetPoints().Modified()

    def _add_widget(self, result: SceneResult, position: NDArray[np.float64]) -> None:
        _, diagonal = self.anchor(result)

        def moved(centre: Any) -> None:
            self.drag_to(np.asarray(centre, dtype=np.float64))

        widget = self.plotter.add_sphere_widget(
            moved, center=tuple(position), radius=diagonal * 0.035, color=LIGHT_HANDLE_COLOUR,
            selected_color=(1.0, 1.0, 1.0), test_callback=False, interaction_event="always", theta_resolution=16,
            phi_resolution=12,
        )
        widget.AddObserver("StartInteractionEvent", lambda *_: self._start_drag())
        widget.AddObserver("EndInteractionEvent", lambda *_: self._end_drag())
        widget.SetEnabled(self.state.view.show_light_widget)
        self.widget = widget

    def set_visible(self, visible: bool) -> None:
        if self.widget is not None:
            self.widget.SetEnabled(bool(visible))
        if "light-ray" in self.plotter.actors:
            self.plotter.actors["light-ray"].SetVisibility(bool(visible))

    # -- dragging ------------------------------------------------------------------------------------------------
    def drag_to(self, point: NDArray[np.float64]) -> None:
        """What moving the handle to ``point`` (mm) does: aim the light there, or place a point light there."""
        result = self.state.result
        if result is None:
            return
        if self.state.settings.light.kind == "point":
            self.state.update_light(position=tuple(float(c) for c in point))
            return
        centre, _ = self.anchor(result)
        offset = np.asarray(point, dtype=np.float64) - centre
        if np.linalg.norm(offset) > 1e-9:
            direction = offset / np.linalg.norm(offset)
            if self.mirrored:  # the handle shows the light mirrored to the near side: the light is its mirror image
                direction = mirror(direction, self._towards_camera)
            self.state.update_light(direction=tuple(float(c) for c in np.round(direction, 6)))

    def _start_drag(self) -> None:
        self.state.dragging = True
        # VTK widgets render the whole window on every mouse move; on a software OpenGL that is as costly as a
        # new result, so during a drag the view is drawn when a result arrives (or at least every
        # DRAG_REDRAW_S while the computation lags), not per mouse event.
        self.plotter.iren.interactor.EnableRenderOff()
        self.plotter.disable_anti_aliasing()

    def _end_drag(self) -> None:
        self.plotter.iren.interactor.EnableRenderOn()
        self.plotter.enable_anti_aliasing("fxaa")
        self.state.dragging = False
        # Put the handle back where it belongs (pulled into the view, or mirrored), where the next drag expects it.
        self.place()

    def follow_settings(self, last_render: float) -> bool:
        """The light changed: move the handle; True when the view should be drawn now (slow results, dragging)."""
        if self.state.result is None or self.widget is None:
            return False
        if self.state.dragging:
            return time.perf_counter() - last_render > DRAG_REDRAW_S
        self._update_ray(self.state.result)
        self.place()
        return False
