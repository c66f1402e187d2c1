"""A pinhole camera in millimetres, shared by every renderer (PyVista, ray-cast, Mitsuba).

The camera looks from ``position`` at ``focal_point``; ``view_up`` fixes the
roll; ``view_angle`` is the full vertical field of view in degrees (VTK's
convention). Images are ``height`` rows by ``width`` columns, row 0 at the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.mesh import Mesh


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
        >>> from sss_core.camera import Camera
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


def default_camera(mesh: Mesh, *, azimuth: float = -60.0, elevation: float = 20.0, view_angle: float = 30.0,
                   zoom: float = 1.0) -> Camera:
    """A camera that frames the mesh's bounding sphere, seen from an azimuth and elevation (degrees).

    Azimuth is measured in the xy plane from -y towards +x; z is up.
    """
    lower, upper = mesh.bounds
    centre = (lower + upper) / 2.0
    radius = float(np.linalg.norm(upper - lower)) / 2.0
    distance = radius / np.sin(np.radians(view_angle) / 2.0) / zoom
    az, el = np.radians(azimuth), np.radians(elevation)
    direction = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
    return Camera(tuple(centre + distance * direction), tuple(centre), (0.0, 0.0, 1.0), view_angle)
