"""Lights and the reflective shadow map seen from them.

The reflective shadow map is a ``(H, W, 4)`` image seen from the light, one
ray per pixel centre: channels 0-2 hold the world position (mm) of the first
surface hit, channel 3 holds N·L with the face normal (0 where nothing is hit
or the surface faces away). A directional light uses an orthographic map
covering the object's bounding sphere; a point light a perspective map whose
cone just holds it.

The first hits are found by rasterizing the triangles into a depth buffer
(``method="raster"``, the default; the kernels are in
:mod:`sss_core.shadow_raster`): a pixel centre belongs to a triangle by the
same edge functions and tie rule as the ``scan`` voxelizer, so a ray through
a shared edge hits exactly one of its triangles, and the nearest triangle
wins. That is the first hit of the pixel's ray, as Open3D's
``RaycastingScene.cast_rays`` (``method="rays"``) finds it, in float64 rather
than float32, and ten times faster. Both use the same rays, positions and N·L.

The seeds the map gives are made in :mod:`sss_core.seeds`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.mesh import Mesh
from sss_core.shadow_raster import _rasterize_nearest, _shade_shadow_map
from sss_core.voxelize import o3d_tensor

LightKind = Literal["directional", "point"]
ShadowMapMethod = Literal["raster", "rays"]


def _unit(vector: tuple[float, float, float] | NDArray[np.floating], what: str) -> NDArray[np.float64]:
    v = np.asarray(vector, dtype=np.float64).reshape(3)
    length = float(np.linalg.norm(v))
    if not np.isfinite(length) or length == 0.0:
        raise SSSInputError(f"The {what} must be a non-zero finite vector; got {tuple(v.tolist())}.")
    return v / length


@dataclass(frozen=True)
class Light:
    """A directional or point light.

    Parameters
    ----------
    kind : {"directional", "point"}, default: "directional"
    direction : tuple of float, default: (-1, 0, 0)
        For a directional light, the direction from the object *towards* the
        light (the L of N·L); (-1, 0, 0) lights the object from the left.
    position : tuple of float, default: (-150, 0, 0)
        For a point light, its position in mm.
    intensity : float, default: 1.0
        Irradiance on a surface facing a directional light, or radiant
        intensity (per steradian) of a point light; r is in mm.
    colour : tuple of float, default: (1, 1, 1)
        RGB scale of the intensity.
    """

    kind: LightKind = "directional"
    direction: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    position: tuple[float, float, float] = (-150.0, 0.0, 0.0)
    intensity: float = 1.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.kind not in ("directional", "point"):
            raise SSSInputError(f"Unknown light kind '{self.kind}'; use 'directional' or 'point'.")
        if self.kind == "directional":
            _unit(self.direction, "light direction")
        if not np.all(np.isfinite(self.position)):
            raise SSSInputError(f"The light position must be finite; got {self.position}.")
        if not np.isfinite(self.intensity) or self.intensity <= 0:
            raise SSSInputError(f"The light intensity must be a positive number; got {self.intensity}.")
        colour = np.asarray(self.colour, dtype=np.float64)
        if colour.shape != (3,) or not np.all(np.isfinite(colour)) or np.any(colour < 0) or not colour.any():
            raise SSSInputError(f"The light colour must be three non-negative numbers, not all zero; got {self.colour}.")

    @property
    def rgb_intensity(self) -> NDArray[np.float64]:
        """I per channel: intensity times colour, ``(3,)``."""
        return float(self.intensity) * np.asarray(self.colour, dtype=np.float64)

    @property
    def unit_direction(self) -> NDArray[np.float64]:
        """Unit vector towards a directional light."""
        return _unit(self.direction, "light direction")


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """A reflective shadow map.

    Parameters
    ----------
    data : numpy.ndarray
        ``(H, W, 4)`` float32: world position (mm, NaN where no hit) and N·L.
    distance : numpy.ndarray
        ``(H, W)`` float32 distance from the light plane or point to the hit (inf where none).
    """

    data: NDArray[np.float32]
    distance: NDArray[np.float32]

    @property
    def position(self) -> NDArray[np.float32]:
        """World position channels, ``(H, W, 3)``."""
        return self.data[..., :3]

    @property
    def n_dot_l(self) -> NDArray[np.float32]:
        """N·L channel, ``(H, W)``."""
        return self.data[..., 3]

    @property
    def lit(self) -> NDArray[np.bool_]:
        """Pixels whose hit faces the light, ``(H, W)``."""
        return self.data[..., 3] > 0


def _basis(axis: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def bounding_sphere(mesh: Mesh) -> tuple[NDArray[np.float64], float]:
    """The sphere the shadow map covers: centre of the bounding box and the farthest vertex from it, in mm.

    The radius has 0.1 % to spare, so no vertex falls on the map's border.
    """
    lower, upper = mesh.bounds
    centre = (lower + upper) / 2.0
    return centre, float(np.linalg.norm(mesh.vertices - centre, axis=1).max()) * 1.001


def shadow_map_resolution_for(
    voxel_size: float, radius: float, *, pixels_per_voxel: float = 3.0, multiple: int = 32
) -> int:
    """Shadow-map pixels per side that put ``pixels_per_voxel`` pixels across a voxel (for a directional light).

    The orthographic map spans the bounding sphere's diameter, so this is
    ``pixels_per_voxel · 2 radius / voxel_size`` rounded up to a multiple of
    ``multiple``, and clipped to the 16 to 8192 that :func:`render_shadow_map`
    takes. A point light's perspective map spreads the same pixels over the
    same sphere seen from closer, so it is at least as fine on the lit side.

    Why 3: a seed is an occupied voxel that some lit hit falls in (or next
    to), so the seed set fills in as the map gets finer. On the bunny,
    against a map of 12 pixels per voxel, 2 pixels per voxel miss 7 % of the
    seed irradiance (mostly seeds one voxel deeper than their neighbours) and
    move the mean vertex radiance by up to 0.7 %; 3 pixels miss 3 % and move
    it by under 0.1 %, as the fixed 512² map does at R = 128 (3 px/voxel
    there, but 1.5 at R = 256, where it misses 11 %).

    Parameters
    ----------
    voxel_size : float
        The grid's voxel edge length h in mm.
    radius : float
        The mesh's bounding-sphere radius in mm (:func:`bounding_sphere`).
    pixels_per_voxel : float, default: 3.0
        Map pixels per voxel edge.
    multiple : int, default: 32
        Round the side up to a multiple of this.

    Examples
    --------
    >>> from sss_core.light import shadow_map_resolution_for
    >>> shadow_map_resolution_for(50.0 / 128, 33.5)
    544
    """
    if not np.isfinite(voxel_size) or voxel_size <= 0 or not np.isfinite(radius) or radius <= 0:
        raise SSSInputError(
            f"The voxel size and bounding radius must be positive millimetres; got {voxel_size} and {radius}."
        )
    if not pixels_per_voxel > 0 or multiple < 1:
        raise SSSInputError(
            f"pixels_per_voxel must be positive and multiple at least 1; got {pixels_per_voxel} and {multiple}."
        )
    side = pixels_per_voxel * 2.0 * radius / voxel_size
    rounded = int(np.ceil(side / multiple - 1e-9)) * multiple
    return int(min(max(rounded, 16), 8192))


def render_shadow_map(
    mesh: Mesh, light: Light, *, resolution: int = 512, scene: object | None = None,
    method: ShadowMapMethod = "raster", cull_back_faces: bool = False,
) -> ShadowMap:
    """Trace the reflective shadow map of a mesh from a light.

    Parameters
    ----------
    mesh : Mesh
        The object in mm.
    light : Light
    resolution : int, default: 512
        Pixels along each side of the map (:func:`shadow_map_resolution_for`
        gives one that follows the voxel size).
    scene : open3d.t.geometry.RaycastingScene, optional
        For ``method="rays"``: a scene already holding the mesh, to skip rebuilding its BVH.
    method : {"raster", "rays"}, default: "raster"
        Rasterize the triangles into a depth buffer (numba), or cast the
        pixels' rays with Open3D (see the module doc); the same first hits.
    cull_back_faces : bool, default: False
        For ``method="raster"``: draw only the faces turned towards the light,
        half the work. The same map for a closed, outward-oriented mesh (what
        :func:`~sss_core.mesh.check_and_repair` gives), whose first hit seen
        from outside is always a face turned towards the viewer; a pixel can
        only differ where a face and the back face meeting it at the outline
        are at one depth to rounding, which then gives a lit hit with N·L ≈ 0
        instead of an unlit one. Leave it off for an open or inside-out mesh.

    Examples
    --------
    >>> from sss_core.data import load_sphere
    >>> from sss_core.light import Light, render_shadow_map
    >>> from sss_core.mesh import scale_to_mm
    >>> rsm = render_shadow_map(scale_to_mm(load_sphere(), size_mm=20), Light(direction=(0, 0, 1)), resolution=64)
    >>> rsm.data.shape, bool(rsm.n_dot_l.max() > 0.99)
    ((64, 64, 4), True)
    """

    if not 4 <= int(resolution) <= 8192:
        raise SSSInputError(f"The shadow-map resolution must be 4 to 8192 pixels; got {resolution}.")
    if method not in ("raster", "rays"):
        raise SSSInputError(f"Unknown shadow-map method '{method}'; use 'raster' or 'rays'.")
    centre, radius = bounding_sphere(mesh)
    n = int(resolution)
    if light.kind == "directional":
        towards = light.unit_direction
        u, v = _basis(towards)
        eye, w, scale = centre + towards * (radius * 1.5), -towards, radius
    else:
        eye = np.asarray(light.position, dtype=np.float64)
        to_centre = centre - eye
        dist = float(np.linalg.norm(to_centre))
        if dist <= radius:
            raise SSSInputError(
                f"The point light at {tuple(light.position)} mm is inside the object's bounding sphere "
                f"(radius {radius:.1f} mm around {tuple(np.round(centre, 1))}); move it further out."
            )
        w = to_centre / dist
        u, v = _basis(-w)
        scale = float(np.tan(np.arcsin(radius / dist)))
    if method == "rays":
        return _shadow_map_by_rays(mesh, light, n, scene, eye, u, v, w, scale)
    relative = mesh.vertices - (eye if light.kind == "point" else centre)
    along_u, along_v, along_w = relative @ u, relative @ v, relative @ w
    if light.kind == "directional":
        px, py = along_u / scale, along_v / scale
        key = 1.5 * radius + along_w  # the distance from the ray's start on the map plane
    else:
        # Every vertex is in front of the light (it is outside the bounding sphere), so along_w > 0.
        px, py = along_u / (along_w * scale), along_v / (along_w * scale)
        key = -1.0 / along_w  # 1/depth is affine in screen space; nearest is largest
    screen = np.empty((len(mesh.vertices), 2))
    screen[:, 0] = (px + 1.0) * (n / 2.0) - 0.5
    screen[:, 1] = (n - 1) - ((py + 1.0) * (n / 2.0) - 0.5)
    nearest = np.full((n, n), np.inf)
    face_of = np.full((n, n), -1, dtype=np.int64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    # Face normals, not smoothed vertex normals: a smoothed box would light its sides through its edges.
    normals = mesh.face_normals()
    if not cull_back_faces:
        drawn = np.ones(len(faces), dtype=np.bool_)
    elif light.kind == "directional":
        drawn = normals @ w < 0.0
    else:
        drawn = np.einsum("ij,ij->i", relative[faces[:, 0]], normals) < 0.0  # the light on the face's outer side
    _rasterize_nearest(screen, np.ascontiguousarray(key), faces, drawn, nearest, face_of)
    data = np.empty((n, n, 4), dtype=np.float32)
    distance = np.empty((n, n), dtype=np.float32)
    _shade_shadow_map(face_of, nearest, normals, light.kind == "point", eye, u, v, w, scale, data, distance)
    return ShadowMap(data, distance)


def _shadow_map_by_rays(
    mesh: Mesh, light: Light, n: int, scene: object | None, eye: NDArray[np.float64], u: NDArray[np.float64],
    v: NDArray[np.float64], w: NDArray[np.float64], scale: float,
) -> ShadowMap:
    """The map by Open3D ray casting, the same rays as :func:`~sss_core.shadow_raster._shade_shadow_map`."""
    if scene is None:
        from sss_core.voxelize import _raycasting_scene

        scene = _raycasting_scene(mesh)
    pixel = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    px, py = np.meshgrid(pixel, pixel[::-1], indexing="xy")
    if light.kind == "directional":
        origins = eye + scale * (px[..., None] * u + py[..., None] * v)
        directions = np.broadcast_to(w, origins.shape)
    else:
        directions = w + scale * (px[..., None] * u + py[..., None] * v)
        directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
        origins = np.broadcast_to(eye, directions.shape)
    rays = np.concatenate([origins, directions], axis=-1).reshape(-1, 6).astype(np.float32)
    hit = scene.cast_rays(o3d_tensor(rays))  # type: ignore[attr-defined]
    t_hit = hit["t_hit"].numpy().reshape(n, n)
    found = np.isfinite(t_hit)
    normals = hit["primitive_normals"].numpy().reshape(n, n, 3).astype(np.float64)
    data = np.full((n, n, 4), np.nan, dtype=np.float32)
    position = origins + directions * np.where(found, t_hit, 0.0)[..., None]
    data[found, :3] = position[found]
    n_dot_l = -np.einsum("ijk,ijk->ij", normals, directions)
    data[..., 3] = np.where(found, np.maximum(n_dot_l, 0.0), 0.0)
    return ShadowMap(data, np.where(found, t_hit, np.inf).astype(np.float32))

