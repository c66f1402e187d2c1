"""Lights, the reflective shadow map seen from them, and the seeds it gives.

The reflective shadow map is a ``(H, W, 4)`` image traced from the light with
Open3D ray casting: channels 0-2 hold the world position (mm) of the first
surface hit, channel 3 holds N·L (0 where nothing is hit or the surface faces
away). A directional light uses an orthographic map covering the object's
bounding sphere; a point light a perspective map whose cone just holds it.

Seeds. Every hit with N·L > 0 falls in a voxel; when that voxel is empty (the
surface passes between voxel centres) the occupied voxel of the surrounding
3×3×3 block whose centre is nearest to the hit takes it. A seed's irradiance is

    E_s = I · mean over its hits of max(0, N·L)         (directional light)
    E_s = I · mean over its hits of max(0, N·L) / r²     (point light, r in mm)

The shadow-map pixels sample the surface evenly in the light's projected
area, so the mean over a voxel's hits is the projected-area-weighted mean
irradiance of the voxel's lit surface: a voxel grazed at the silhouette gets a
dim seed, a voxel facing the light a bright one, and the value changes smoothly
as the light moves.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.mesh import Mesh
from sss_core.voxelize import VoxelGrid, o3d_tensor

LightKind = Literal["directional", "point"]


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


@dataclass(frozen=True, eq=False)
class Seeds:
    """Seed voxels and their initial values.

    Parameters
    ----------
    voxel_index : numpy.ndarray
        ``(k,)`` int64 C-order linear indices into the grid, sorted, unique.
    factor : numpy.ndarray
        ``(k,)`` E_s / I, the part of the light each seed receives.
    irradiance : numpy.ndarray
        ``(k, 3)`` E_s per channel.
    hits : numpy.ndarray
        ``(k,)`` number of shadow-map hits the seed combines.
    """

    voxel_index: NDArray[np.int64]
    factor: NDArray[np.float64]
    irradiance: NDArray[np.float64]
    hits: NDArray[np.int64]

    @property
    def initial_depth(self) -> NDArray[np.float64]:
        """−ln(E_s / I) per seed, the weight of its edge from the virtual super-source."""
        return -np.log(self.factor)

    def __len__(self) -> int:
        return int(len(self.voxel_index))


def _basis(axis: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def render_shadow_map(mesh: Mesh, light: Light, *, resolution: int = 512, scene: object | None = None) -> ShadowMap:
    """Trace the reflective shadow map of a mesh from a light.

    Parameters
    ----------
    mesh : Mesh
        The object in mm.
    light : Light
    resolution : int, default: 512
        Pixels along each side of the map.
    scene : open3d.t.geometry.RaycastingScene, optional
        A scene already holding the mesh, to skip rebuilding its BVH.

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
    if scene is None:
        from sss_core.voxelize import _raycasting_scene

        scene = _raycasting_scene(mesh)
    lower, upper = mesh.bounds
    centre = (lower + upper) / 2.0
    radius = float(np.linalg.norm(mesh.vertices - centre, axis=1).max()) * 1.001
    n = int(resolution)
    pixel = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    px, py = np.meshgrid(pixel, pixel[::-1], indexing="xy")
    if light.kind == "directional":
        towards = light.unit_direction
        u, v = _basis(towards)
        origins = centre + towards * (radius * 1.5) + radius * (px[..., None] * u + py[..., None] * v)
        directions = np.broadcast_to(-towards, origins.shape)
    else:
        eye = np.asarray(light.position, dtype=np.float64)
        to_centre = centre - eye
        dist = float(np.linalg.norm(to_centre))
        if dist <= radius:
            raise SSSInputError(
                f"The point light at {tuple(light.position)} mm is inside the object's bounding sphere "
                f"(radius {radius:.1f} mm around {tuple(np.round(centre, 1))}); move it further out."
            )
        forward = to_centre / dist
        u, v = _basis(-forward)
        half = np.tan(np.arcsin(radius / dist))
        directions = forward + half * (px[..., None] * u + py[..., None] * v)
        directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
        origins = np.broadcast_to(eye, directions.shape)
    rays = np.concatenate([origins, directions], axis=-1).reshape(-1, 6).astype(np.float32)
    hit = scene.cast_rays(o3d_tensor(rays))  # type: ignore[attr-defined]
    t_hit = hit["t_hit"].numpy().reshape(n, n)
    found = np.isfinite(t_hit)
    # Face normals, not smoothed vertex normals: a smoothed box would light its sides through its edges.
    normals = hit["primitive_normals"].numpy().reshape(n, n, 3).astype(np.float64)
    data = np.full((n, n, 4), np.nan, dtype=np.float32)
    data[..., 3] = 0.0
    position = origins + directions * np.where(found, t_hit, 0.0)[..., None]
    data[found, :3] = position[found]
    # N·L with L from the hit towards the light: -ray direction.
    n_dot_l = -np.einsum("ijk,ijk->ij", normals, directions)
    data[..., 3] = np.where(found, np.maximum(n_dot_l, 0.0), 0.0)
    return ShadowMap(data, np.where(found, t_hit, np.inf).astype(np.float32))


@numba.njit(cache=True, nogil=True)
def _bin_hits(
    points: NDArray[np.float64],
    weight: NDArray[np.float64],
    occupancy: NDArray[np.bool_],
    origin: NDArray[np.float64],
    voxel_size: float,
    weight_sum: NDArray[np.float64],
    hit_count: NDArray[np.int64],
) -> int:
    """Add each hit to its voxel, or to the nearest occupied voxel of the 3×3×3 block; return hits dropped."""
    nx, ny, nz = occupancy.shape
    dropped = 0
    for h in range(points.shape[0]):
        fx = (points[h, 0] - origin[0]) / voxel_size
        fy = (points[h, 1] - origin[1]) / voxel_size
        fz = (points[h, 2] - origin[2]) / voxel_size
        i = min(max(int(np.floor(fx + 0.5)), 1), nx - 2)
        j = min(max(int(np.floor(fy + 0.5)), 1), ny - 2)
        k = min(max(int(np.floor(fz + 0.5)), 1), nz - 2)
        if not occupancy[i, j, k]:
            best = np.inf
            bi, bj, bk = -1, -1, -1
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    for dk in range(-1, 2):
                        if occupancy[i + di, j + dj, k + dk]:
                            d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                            if d2 < best:
                                best, bi, bj, bk = d2, i + di, j + dj, k + dk
            if bi < 0:
                dropped += 1  # a feature thinner than the grid resolves
                continue
            i, j, k = bi, bj, bk
        linear = (i * ny + j) * nz + k
        weight_sum[linear] += weight[h]
        hit_count[linear] += 1
    return dropped


def seeds_from_shadow_map(grid: VoxelGrid, shadow_map: ShadowMap, light: Light) -> Seeds:
    """Seed voxels and their irradiance from a reflective shadow map (see the module doc).

    Examples
    --------
    >>> from sss_core.data import load_sphere
    >>> from sss_core.light import Light, render_shadow_map, seeds_from_shadow_map
    >>> from sss_core.mesh import scale_to_mm
    >>> from sss_core.voxelize import solid_voxelize
    >>> mesh = scale_to_mm(load_sphere(), size_mm=20)
    >>> light = Light(direction=(0, 0, 1))
    >>> seeds = seeds_from_shadow_map(solid_voxelize(mesh, resolution=16), render_shadow_map(mesh, light), light)
    >>> bool(len(seeds) > 0 and (seeds.factor <= 1).all())
    True
    """
    lit = shadow_map.lit
    points = shadow_map.position[lit].astype(np.float64)
    weight = shadow_map.n_dot_l[lit].astype(np.float64)
    if light.kind == "point":
        eye = np.asarray(light.position, dtype=np.float64)
        weight = weight / np.sum((points - eye) ** 2, axis=1)
    if len(points) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Seeds(empty, np.zeros(0), np.zeros((0, 3)), empty)
    weight_sum = np.zeros(grid.occupancy.size)
    hit_count = np.zeros(grid.occupancy.size, dtype=np.int64)
    _bin_hits(points, weight, grid.occupancy, grid.origin, grid.voxel_size, weight_sum, hit_count)
    voxel_index = np.flatnonzero(weight_sum > 0)
    hits = hit_count[voxel_index]
    factor = weight_sum[voxel_index] / hits
    return Seeds(voxel_index.astype(np.int64), factor, factor[:, None] * light.rgb_intensity, hits.astype(np.int64))
