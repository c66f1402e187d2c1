"""The views' camera as a :class:`sss_core.geometry.camera.Camera`: read from a plotter, put on one, and the first framing.

Every 3D view of the app (the main view, the side-by-side comparison, the
offscreen picture) frames an object with :func:`initial_camera`, which is
:func:`sss_core.geometry.camera.framing` with the angles of :mod:`sss_core.scenes.defaults`
(front-left, a little above), the same camera ``sss render`` uses.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.geometry.camera import Camera, framing
from sss_core.scenes import defaults


def initial_camera(lower: NDArray[np.floating], upper: NDArray[np.floating]) -> Camera:
    """The camera a view opens with on the box ``lower``–``upper`` (mm).

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.view_camera import initial_camera
    >>> camera = initial_camera(np.full(3, -1.0), np.full(3, 1.0))
    >>> camera.focal_point, camera.position[1] < 0 < camera.position[2]
    ((0.0, 0.0, 0.0), True)
    """
    return framing(np.asarray(lower, float), np.asarray(upper, float), azimuth=defaults.CAMERA_AZIMUTH_DEG,
                   elevation=defaults.CAMERA_ELEVATION_DEG, view_angle=defaults.CAMERA_VIEW_ANGLE_DEG,
                   zoom=defaults.CAMERA_ZOOM)


def camera_of(plotter: Any) -> Camera:
    """The plotter's (active renderer's) camera."""
    camera = plotter.camera
    return Camera(tuple(float(v) for v in camera.position), tuple(float(v) for v in camera.focal_point),
                  tuple(float(v) for v in camera.up), float(camera.view_angle))


def put_camera(plotter: Any, camera: Camera) -> None:
    """Set the plotter's camera (position, focal point, up, view angle) and fit its clipping range."""
    plotter.camera_position = [camera.position, camera.focal_point, camera.view_up]
    plotter.camera.view_angle = float(camera.view_angle)
    plotter.reset_camera_clipping_range()


def viewport_size(plotter: Any) -> tuple[int, int]:
    """Width and height of the plotter's active renderer in pixels (at least 1 each, before it has a size)."""
    width, height = plotter.renderer.GetSize()
    return max(int(width), 1), max(int(height), 1)


#: The standard views: where the camera looks from (a direction from the object) and its up, as ParaView names
#: them. z is up in every scene; the views along z look with +y up.
STANDARD_VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "+x": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "-x": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "+y": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "-y": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "+z": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "-z": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "isometric": ((1.0, -1.0, 1.0), (0.0, 0.0, 1.0)),
}


def standard_camera(lower: NDArray[np.floating], upper: NDArray[np.floating], name: str) -> Camera:
    """A standard view of the box ``lower``–``upper``: from ``name``'s side, as far as the first framing.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.view_camera import standard_camera
    >>> camera = standard_camera(np.full(3, -1.0), np.full(3, 1.0), "+x")
    >>> camera.position[0] > 0 and camera.position[1:] == (0.0, 0.0), camera.view_up
    (True, (0.0, 0.0, 1.0))
    """
    if name not in STANDARD_VIEWS:
        raise ValueError(f"There is no standard view '{name}'; choose from {', '.join(STANDARD_VIEWS)}.")
    first = initial_camera(lower, upper)
    distance = float(np.linalg.norm(np.subtract(first.position, first.focal_point)))
    direction, up = STANDARD_VIEWS[name]
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    focal = np.asarray(first.focal_point, float)
    position = tuple(float(v) for v in focal + distance * unit)
    return Camera(position, first.focal_point, up, first.view_angle)
