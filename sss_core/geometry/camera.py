"""A pinhole camera in millimetres, shared by every renderer (PyVista, ray-cast, Mitsuba).

The camera looks from ``position`` at ``focal_point``; ``view_up`` fixes the
roll; ``view_angle`` is the full vertical field of view in degrees (VTK's
convention). Images are ``height`` rows by ``width`` columns, row 0 at the top.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh


@dataclass(frozen=True)
class Camera:
    """A pinhole camera.

    Parameters
    ----------
    position, focal_point, view_up : tuple of float
    view_angle : float, default: 30.0
        Vertical field of view, degrees.
    """

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    view_up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    view_angle: float = 30.0

    def __post_init__(self) -> None:
        eye, target = np.asarray(self.position, float), np.asarray(self.focal_point, float)
        if not (np.all(np.isfinite(eye)) and np.all(np.isfinite(target))) or np.allclose(eye, target):
            raise SSSInputError("The camera position and focal point must be finite and different.")
        if not 1.0 <= self.view_angle <= 170.0:
            raise SSSInputError(f"The camera view angle must be 1 to 170 degrees; got {self.view_angle}.")

    def to_dict(self) -> dict[str, Any]:
        """The camera as JSON-ready data (sessions, comparison reports); :meth:`from_dict` reads it back.

        Examples
        --------
        >>> from sss_core.geometry.camera import Camera
        >>> camera = Camera(position=(0.0, -100.0, 0.0))
        >>> Camera.from_dict(camera.to_dict()) == camera
        True
        """
        return {"position": [float(v) for v in self.position], "focal_point": [float(v) for v in self.focal_point],
                "view_up": [float(v) for v in self.view_up], "view_angle": float(self.view_angle)}

    @classmethod
    def from_dict(cls, data: object, *, what: str = "camera") -> Camera:
        """A camera from :meth:`to_dict` data; anything malformed is one sentence naming the key.

        ``view_up`` and ``view_angle`` may be left out (z up, 30 degrees).
        """
        if not isinstance(data, Mapping):
            raise SSSInputError(f"The {what} must be a table with position, focal_point, view_up and view_angle.")
        missing = [key for key in ("position", "focal_point") if key not in data]
        if missing:
            raise SSSInputError(f"The {what} has no {' or '.join(missing)}.")
        unknown = sorted(set(data) - {"position", "focal_point", "view_up", "view_angle"})
        if unknown:
            raise SSSInputError(f"The {what} has unknown keys: {', '.join(map(str, unknown))}.")
        vectors = {key: _vector(data[key], f"the {what}'s {key}") for key in ("position", "focal_point", "view_up")
                   if key in data}
        angle = data.get("view_angle", 30.0)
        if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not np.isfinite(angle):
            raise SSSInputError(f"The {what}'s view_angle must be a number of degrees; got {angle!r}.")
        return cls(vectors["position"], vectors["focal_point"], vectors.get("view_up", (0.0, 0.0, 1.0)), float(angle))

    def frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Unit forward, right and up vectors."""
        forward = np.asarray(self.focal_point, float) - np.asarray(self.position, float)
        forward /= np.linalg.norm(forward)
        up = np.asarray(self.view_up, float)
        right = np.cross(forward, up)
        if np.linalg.norm(right) < 1e-9:
            right = np.cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    def rays(self, width: int, height: int) -> NDArray[np.float64]:
        """``(height, width, 6)`` ray origins and unit directions through pixel centres.

        Examples
        --------
        >>> from sss_core.geometry.camera import Camera
        >>> rays = Camera(position=(0, -100, 0)).rays(4, 3)
        >>> rays.shape
        (3, 4, 6)
        """
        forward, right, up = self.frame()
        tan_half = np.tan(np.radians(self.view_angle) / 2.0)
        aspect = width / height
        xs = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * tan_half * aspect
        ys = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * tan_half
        px, py = np.meshgrid(xs, ys, indexing="xy")
        directions = forward + px[..., None] * right + py[..., None] * up
        directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
        origins = np.broadcast_to(np.asarray(self.position, float), directions.shape)
        return np.concatenate([origins, directions], axis=-1)

    def project(self, points: NDArray[np.float64], width: int, height: int) -> tuple[
            NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
        """The pixel each point falls in: ``(row, col, depth, inside)`` for ``(n, 3)`` points.

        The inverse of :meth:`rays` (a pixel's ray passes through the points
        that project into it). ``depth`` is the distance along the view
        direction; ``inside`` is true for points in front of the camera and
        within the image.

        Examples
        --------
        >>> import numpy as np
        >>> from sss_core.geometry.camera import Camera
        >>> camera = Camera(position=(0, -100, 0))
        >>> row, col, depth, inside = camera.project(np.array([[0.0, 0.0, 0.0]]), 5, 3)
        >>> int(row[0]), int(col[0]), float(depth[0]), bool(inside[0])
        (1, 2, 100.0, True)
        """
        forward, right, up = self.frame()
        offset = np.asarray(points, float) - np.asarray(self.position, float)
        depth = offset @ forward
        tan_half = np.tan(np.radians(self.view_angle) / 2.0)
        safe_depth = np.where(depth > 1e-9, depth, 1.0)
        x = (offset @ right) / safe_depth / (tan_half * width / height)
        y = (offset @ up) / safe_depth / tan_half
        col = np.floor(np.clip((x + 1.0) / 2.0 * width, -1.0, width)).astype(np.int64)
        row = np.floor(np.clip((1.0 - y) / 2.0 * height, -1.0, height)).astype(np.int64)
        inside = (depth > 1e-9) & (col >= 0) & (col < width) & (row >= 0) & (row < height)
        return row, col, depth, inside


def _vector(value: object, what: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise SSSInputError(f"{what[0].upper() + what[1:]} must be three numbers; got {value!r}.")
    numbers = []
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float, np.number)) or not np.isfinite(item):
            raise SSSInputError(f"{what[0].upper() + what[1:]} must be three finite numbers; got {value!r}.")
        numbers.append(float(item))
    return (numbers[0], numbers[1], numbers[2])


def framing(lower: NDArray[np.float64], upper: NDArray[np.float64], *, azimuth: float = -60.0,
            elevation: float = 20.0, view_angle: float = 30.0, zoom: float = 1.0) -> Camera:
    """The one framing rule: a camera whose view cone holds the bounding sphere of the box ``lower``–``upper``.

    Seen from ``azimuth`` and ``elevation`` (degrees); azimuth is measured in
    the xy plane from -y towards +x, z is up; ``zoom`` > 1 comes closer. Every
    view (the window's main and comparison views, ``sss render``, Mitsuba, the
    examples) frames a scene with this.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.camera import framing
    >>> camera = framing(np.zeros(3), np.full(3, 10.0), azimuth=0.0, elevation=0.0)
    >>> camera.focal_point, round(camera.position[1], 2)
    ((5.0, 5.0, 5.0), -28.46)
    """
    if not (np.isfinite(zoom) and zoom > 0):
        raise SSSInputError(f"The zoom must be a positive number; got {zoom}.")
    if not (np.isfinite(azimuth) and np.isfinite(elevation)):
        raise SSSInputError("The camera's azimuth and elevation must be finite numbers of degrees.")
    if not 1.0 <= view_angle <= 170.0:
        raise SSSInputError(f"The camera view angle must be 1 to 170 degrees; got {view_angle}.")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = (lower + upper) / 2.0
    radius = max(float(np.linalg.norm(upper - lower)) / 2.0, 1e-9)
    distance = radius / np.sin(np.radians(view_angle) / 2.0) / zoom
    az, el = np.radians(azimuth), np.radians(elevation)
    direction = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
    up = (0.0, 0.0, 1.0) if abs(direction[2]) < 0.999 else (0.0, 1.0, 0.0)
    eye = centre + distance * direction
    return Camera((float(eye[0]), float(eye[1]), float(eye[2])),
                  (float(centre[0]), float(centre[1]), float(centre[2])), up, float(view_angle))


def default_camera(mesh: Mesh, *, azimuth: float = -60.0, elevation: float = 20.0, view_angle: float = 30.0,
                   zoom: float = 1.0) -> Camera:
    """A camera that frames the mesh's bounding sphere (:func:`framing` of its bounds)."""
    lower, upper = mesh.bounds
    return framing(lower, upper, azimuth=azimuth, elevation=elevation, view_angle=view_angle, zoom=zoom)
