"""A linear radiance image of any per-vertex estimate, seen by a :class:`~sss_core.geometry.camera.Camera`.

This is how the method (and any other per-vertex estimate: the dipole,
tetrahedral diffusion) is put in the same image space as the path-traced
reference: one ray per pixel through the pixel centre, exactly
:meth:`Camera.rays(width, height) <sss_core.geometry.camera.Camera.rays>`, cast against
the mesh with Open3D's ``RaycastingScene``. Where a ray hits triangle
``(a, b, c)`` at Open3D's barycentric coordinates ``(u, v)`` the pixel takes

    L = (1 − u − v) · L[a] + u · L[b] + v · L[c]

per channel, the same linear interpolation a Gouraud-shaded render would do,
but with no lighting, no tone mapping and no gamma: the pixel *is* the
estimate's radiance (or exitance) in its own units. Background pixels are 0
and outside the mask.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import _raycasting_scene

MAX_IMAGE_SIDE = 16384


def render_linear_image(
    mesh: Mesh,
    vertex_radiance: NDArray[np.floating],
    camera: Camera,
    width: int,
    height: int,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Ray-cast ``mesh`` from ``camera`` and interpolate per-vertex radiance at the first hit.

    Parameters
    ----------
    mesh : Mesh
        The scene mesh (vertices in mm).
    vertex_radiance : numpy.ndarray
        ``(n_vertices, C)`` linear values per vertex (C is 3 for RGB); a
        ``(n_vertices,)`` array is taken as one channel.
    camera : Camera
        The pinhole camera; rays are exactly ``camera.rays(width, height)``.
    width, height : int
        Image size in pixels, row 0 at the top.

    Returns
    -------
    image : numpy.ndarray
        ``(height, width, C)`` float64 linear image, 0 on the background.
    mask : numpy.ndarray
        ``(height, width)`` bool, True where the pixel's ray hits the mesh.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.camera import Camera
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.geometry.raster import render_linear_image
    >>> sphere = load_sphere()
    >>> image, mask = render_linear_image(sphere, np.full((len(sphere.vertices), 3), 0.5),
    ...                                   Camera(position=(0, -10, 0)), 32, 24)
    >>> image.shape, bool(mask[12, 16]), bool(mask[0, 0])
    ((24, 32, 3), True, False)
    >>> float(image[12, 16, 0])
    0.5
    """
    import open3d as o3d

    for label, value in (("width", width), ("height", height)):
        if not isinstance(value, (int, np.integer)) or not 1 <= int(value) <= MAX_IMAGE_SIDE:
            raise SSSInputError(
                f"The image {label} must be a whole number of 1 to {MAX_IMAGE_SIDE} pixels; got {value}."
            )
    values = np.asarray(vertex_radiance, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != len(mesh.vertices):
        raise SSSInputError(
            f"The vertex radiance must have one row per mesh vertex ({len(mesh.vertices)}); got shape {values.shape}."
        )
    if not np.all(np.isfinite(values)):
        raise SSSInputError("The vertex radiance has non-finite values (NaN or infinity); it cannot be rendered.")
    width, height = int(width), int(height)
    scene = _raycasting_scene(mesh)
    rays = camera.rays(width, height).reshape(-1, 6).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))  # type: ignore[attr-defined,call-overload]
    mask = np.isfinite(hit["t_hit"].numpy())
    image = np.zeros((width * height, values.shape[1]))
    if mask.any():
        primitive = hit["primitive_ids"].numpy().astype(np.int64)[mask]
        uv = hit["primitive_uvs"].numpy().astype(np.float64)[mask]
        corners = mesh.faces[primitive]
        weights = np.column_stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]])
        image[mask] = np.einsum("pk,pkc->pc", weights, values[corners])
    return image.reshape(height, width, -1), mask.reshape(height, width)
