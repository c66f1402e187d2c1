"""Lights, the reflective shadow map seen from them, and the seeds it gives.

The reflective shadow map is a ``(H, W, 4)`` image seen from the light, one
ray per pixel centre: channels 0-2 hold the world position (mm) of the first
surface hit, channel 3 holds N·L with the face normal (0 where nothing is hit
or the surface faces away). A directional light uses an orthographic map
covering the object's bounding sphere; a point light a perspective map whose
cone just holds it.

The first hits are found by rasterizing the triangles into a depth buffer
(``method="raster"``, the default, numba): a pixel centre belongs to a
triangle by the same edge functions and tie rule as the ``scan`` voxelizer, so
a ray through a shared edge hits exactly one of its triangles, and the nearest
triangle wins. That is the first hit of the pixel's ray, as Open3D's
``RaycastingScene.cast_rays`` (``method="rays"``) finds it, in float64 rather
than float32, and ten times faster. Both use the same rays, positions and N·L.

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


@numba.njit(cache=True, nogil=True, inline="always")
def _canonical_edge(
    screen: NDArray[np.float64], p: int, q: int
) -> tuple[float, float, float, float, float, float]:
    """Start, step, orientation and tie sign of edge p→q, from its end with the smaller (x, y).

    Returns ``(x0, y0, dx, dy, flip, tie)``: the edge function at (x, y) is
    ``flip · (dx (y − y0) − dy (x − x0))``, as in
    :func:`sss_core.voxelize._edge_side`, and ``tie`` is its sign for a
    pixel exactly on the edge (simulation of simplicity), already multiplied by
    ``flip``; 0 for an edge seen end-on.
    """
    flip = 1.0
    if screen[q, 0] < screen[p, 0] or (screen[q, 0] == screen[p, 0] and screen[q, 1] < screen[p, 1]):
        p, q = q, p
        flip = -1.0
    x0, y0 = screen[p, 0], screen[p, 1]
    dx, dy = screen[q, 0] - x0, screen[q, 1] - y0
    if dy != 0.0:
        tie = -1.0 if dy > 0.0 else 1.0
    elif dx != 0.0:
        tie = 1.0 if dx > 0.0 else -1.0
    else:
        tie = 0.0
    return x0, y0, dx, dy, flip, tie * flip


@numba.njit(cache=True, nogil=True)
def _rasterize_nearest(
    screen: NDArray[np.float64], key: NDArray[np.float64], faces: NDArray[np.int64], drawn: NDArray[np.bool_],
    nearest: NDArray[np.float64], face_of: NDArray[np.int64],
) -> None:
    """Depth-buffer the ``drawn`` triangles: per pixel, the smallest interpolated ``key`` and its face (-1: none).

    ``screen`` holds each vertex's (column, row) with pixel centres at whole
    numbers; ``key`` is affine in screen space over a triangle (distance for an
    orthographic map, −1/depth for a perspective one), so its barycentric
    interpolation is exact. ``nearest`` must start at +inf and ``face_of`` at -1.

    A pixel centre is in a triangle when its three edge functions have one
    sign, with the canonical evaluation and tie rule of the ``scan``
    voxelizer, so the two triangles of an edge agree bit for bit. Each edge's
    set-up and each row's first product are hoisted out of the pixel loop (the
    same float operations on the same values), and the sign tests are
    branch-free: a pixel costs one unpredictable branch.
    """
    rows, cols = nearest.shape
    for f in range(faces.shape[0]):
        if not drawn[f]:
            continue
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, ay, bx, by, cx, cy = screen[a, 0], screen[a, 1], screen[b, 0], screen[b, 1], screen[c, 0], screen[c, 1]
        x_lo, x_hi = max(int(np.ceil(min(ax, bx, cx))), 0), min(int(np.floor(max(ax, bx, cx))), cols - 1)
        y_lo, y_hi = max(int(np.ceil(min(ay, by, cy))), 0), min(int(np.floor(max(ay, by, cy))), rows - 1)
        if x_lo > x_hi or y_lo > y_hi:
            continue
        # Edge e is opposite corner e: (b, c), (c, a), (a, b); its function is corner e's barycentric weight.
        x0, y0, dx0, dy0, f0, t0 = _canonical_edge(screen, b, c)
        x1, y1, dx1, dy1, f1, t1 = _canonical_edge(screen, c, a)
        x2, y2, dx2, dy2, f2, t2 = _canonical_edge(screen, a, b)
        if t0 == 0.0 or t1 == 0.0 or t2 == 0.0:
            continue  # an edge seen end-on: the triangle has no area on the map
        ka, kb, kc = key[a], key[b], key[c]
        for row in range(y_lo, y_hi + 1):
            y = float(row)
            r0, r1, r2 = dx0 * (y - y0), dx1 * (y - y1), dx2 * (y - y2)
            for col in range(x_lo, x_hi + 1):
                x = float(col)
                w0 = (r0 - dy0 * (x - x0)) * f0
                w1 = (r1 - dy1 * (x - x1)) * f1
                w2 = (r2 - dy2 * (x - x2)) * f2
                g0 = w0 if w0 != 0.0 else t0
                g1 = w1 if w1 != 0.0 else t1
                g2 = w2 if w2 != 0.0 else t2
                if ((g0 > 0.0) & (g1 > 0.0) & (g2 > 0.0)) | ((g0 < 0.0) & (g1 < 0.0) & (g2 < 0.0)):
                    total = w0 + w1 + w2
                    if total != 0.0:
                        value = (w0 * ka + w1 * kb + w2 * kc) / total
                        if value < nearest[row, col]:
                            nearest[row, col] = value
                            face_of[row, col] = f


@numba.njit(cache=True, nogil=True)
def _shade_shadow_map(
    face_of: NDArray[np.int64], nearest: NDArray[np.float64], normals: NDArray[np.float64],
    perspective: bool, eye: NDArray[np.float64], u: NDArray[np.float64], v: NDArray[np.float64],
    w: NDArray[np.float64], scale: float, data: NDArray[np.float32], distance: NDArray[np.float32],
) -> None:
    """Positions, N·L and distances of the first hits, one pixel at a time.

    Orthographic (``perspective`` False): the ray of pixel (px, py) starts at
    ``eye + scale (px u + py v)`` and runs along ``w``; ``nearest`` is its
    distance. Perspective: it starts at ``eye`` and runs along the unit vector
    of ``w + scale (px u + py v)``; ``nearest`` is −1/depth along ``w``.
    px, py are in [−1, 1], py up, row 0 at the top.
    """
    rows, cols = face_of.shape
    for row in range(rows):
        py = (rows - 1 - row + 0.5) / rows * 2.0 - 1.0
        for col in range(cols):
            f = face_of[row, col]
            if f < 0:
                for ch in range(3):
                    data[row, col, ch] = np.nan
                data[row, col, 3] = 0.0
                distance[row, col] = np.inf
                continue
            px = (col + 0.5) / cols * 2.0 - 1.0
            if perspective:
                dx = w[0] + scale * (px * u[0] + py * v[0])
                dy = w[1] + scale * (px * u[1] + py * v[1])
                dz = w[2] + scale * (px * u[2] + py * v[2])
                length = np.sqrt(dx * dx + dy * dy + dz * dz)
                t = (-1.0 / nearest[row, col]) * length
                dx, dy, dz = dx / length, dy / length, dz / length
                ox, oy, oz = eye[0], eye[1], eye[2]
            else:
                dx, dy, dz = w[0], w[1], w[2]
                t = nearest[row, col]
                ox = eye[0] + scale * (px * u[0] + py * v[0])
                oy = eye[1] + scale * (px * u[1] + py * v[1])
                oz = eye[2] + scale * (px * u[2] + py * v[2])
            data[row, col, 0] = ox + dx * t
            data[row, col, 1] = oy + dy * t
            data[row, col, 2] = oz + dz * t
            # N·L with L from the hit towards the light: −ray direction.
            n_dot_l = -(normals[f, 0] * dx + normals[f, 1] * dy + normals[f, 2] * dz)
            data[row, col, 3] = max(n_dot_l, 0.0)
            distance[row, col] = t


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
    """The map by Open3D ray casting, the same rays as :func:`_shade_shadow_map`."""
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


@numba.njit(cache=True, nogil=True, inline="always")
def _slot_of(keys: NDArray[np.int64], shift: int, linear: int) -> int:
    """The slot holding ``linear`` in the open-addressing table of 2**(64 - shift) slots, or the empty one for it.

    Fibonacci hashing: the top bits of linear · 2⁶⁴/φ, which depend on every
    bit of the index, so voxels a row or a slice apart do not collide.
    """
    mask = np.int64(keys.shape[0] - 1)
    product = np.uint64(linear) * np.uint64(0x9E3779B97F4A7C15)
    slot = np.int64(product >> np.uint64(shift)) & mask
    while keys[slot] != linear and keys[slot] != -1:
        slot = (slot + np.int64(1)) & mask
    return int(slot)


@numba.njit(cache=True, nogil=True, inline="always")
def _nearest_occupied(
    occupancy: NDArray[np.bool_], i: int, j: int, k: int, fx: float, fy: float, fz: float
) -> tuple[int, int, int]:
    """The occupied voxel of the 3×3×3 block around (i, j, k) whose centre is nearest to (fx, fy, fz).

    Ties go to the first in (di, dj, dk) order; (-1, -1, -1) when the block is
    empty. The point lies in voxel (i, j, k), so a neighbour on the far side of
    any axis is at least 1 voxel away: when one of the 7 on the point's side
    is nearer than that, it is the answer and the other 19 need no look
    (the same voxel, ties included, as the full scan, which runs otherwise).
    """
    best = np.inf
    bi, bj, bk = -1, -1, -1
    si = 1 if fx >= i else -1
    sj = 1 if fy >= j else -1
    sk = 1 if fz >= k else -1
    for di in range(-1, 2):
        if di == -si:
            continue
        for dj in range(-1, 2):
            if dj == -sj:
                continue
            for dk in range(-1, 2):
                if dk == -sk:
                    continue
                if occupancy[i + di, j + dj, k + dk]:
                    d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                    if d2 < best:
                        best, bi, bj, bk = d2, i + di, j + dj, k + dk
    if best < 1.0:
        return bi, bj, bk
    best = np.inf
    bi, bj, bk = -1, -1, -1
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                if occupancy[i + di, j + dj, k + dk]:
                    d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                    if d2 < best:
                        best, bi, bj, bk = d2, i + di, j + dj, k + dk
    return bi, bj, bk


@numba.njit(cache=True, nogil=True)
def _bin_hits(
    data: NDArray[np.float32],
    start: int,
    point_light: bool,
    eye: NDArray[np.float64],
    occupancy: NDArray[np.bool_],
    origin: NDArray[np.float64],
    voxel_size: float,
    keys: NDArray[np.int64],
    shift: int,
    weight_sum: NDArray[np.float64],
    hit_count: NDArray[np.int64],
    used: int,
) -> tuple[int, int, int]:
    """Sum lit pixels' weights into their voxels (or the nearest occupied one of the 3×3×3 block).

    A pass over the shadow map ``(H, W, 4)`` in row order from flat pixel
    ``start``. The weight is N·L, divided by the squared distance (mm²) to
    ``eye`` for a point light. Voxels live in an open-addressing hash table
    (``keys``: C-order linear index or -1; :func:`_slot_of`) holding ``used``
    of its slots, so memory and time follow the seeds, not the grid (a dense
    grid-sized accumulator is 16 bytes a voxel, 275 MB at R = 256). The pass
    stops before a pixel that would fill the table past half, for the caller
    to grow it and go on.

    Returns the flat pixel to resume from (H·W when done), the slots used and
    the hits dropped (a feature thinner than the grid resolves).
    """
    nx, ny, nz = occupancy.shape
    height, width = data.shape[0], data.shape[1]
    capacity = keys.shape[0]
    dropped = 0
    # Neighbouring pixels mostly land in the same voxel: remember the last one's slot.
    last_linear, last_slot = -1, -1
    for row in range(start // width, height):
        for col in range(start % width if row == start // width else 0, width):
            n_dot_l = data[row, col, 3]
            if not n_dot_l > 0.0:
                continue
            x, y, z = float(data[row, col, 0]), float(data[row, col, 1]), float(data[row, col, 2])
            weight = float(n_dot_l)
            if point_light:
                weight = weight / ((x - eye[0]) ** 2 + (y - eye[1]) ** 2 + (z - eye[2]) ** 2)
            fx = (x - origin[0]) / voxel_size
            fy = (y - origin[1]) / voxel_size
            fz = (z - origin[2]) / voxel_size
            i = min(max(int(np.floor(fx + 0.5)), 1), nx - 2)
            j = min(max(int(np.floor(fy + 0.5)), 1), ny - 2)
            k = min(max(int(np.floor(fz + 0.5)), 1), nz - 2)
            if not occupancy[i, j, k]:
                i, j, k = _nearest_occupied(occupancy, i, j, k, fx, fy, fz)
                if i < 0:
                    dropped += 1
                    continue
            linear = (i * ny + j) * nz + k
            if linear == last_linear:
                weight_sum[last_slot] += weight
                hit_count[last_slot] += 1
                continue
            slot = _slot_of(keys, shift, linear)
            if keys[slot] == -1:
                if 2 * (used + 1) > capacity:
                    return row * width + col, used, dropped
                keys[slot] = linear
                used += 1
            weight_sum[slot] += weight
            hit_count[slot] += 1
            last_linear, last_slot = linear, slot
    return height * width, used, dropped


@numba.njit(cache=True, nogil=True)
def _grown_table(
    keys: NDArray[np.int64], shift: int, weight_sum: NDArray[np.float64], hit_count: NDArray[np.int64]
) -> tuple[NDArray[np.int64], int, NDArray[np.float64], NDArray[np.int64]]:
    """The hash table with twice the slots, every entry moved over."""
    new_keys = np.full(2 * keys.shape[0], -1, dtype=np.int64)
    new_sum = np.zeros(2 * keys.shape[0])
    new_count = np.zeros(2 * keys.shape[0], dtype=np.int64)
    for old in range(keys.shape[0]):
        if keys[old] != -1:
            slot = _slot_of(new_keys, shift - 1, keys[old])
            new_keys[slot] = keys[old]
            new_sum[slot] = weight_sum[old]
            new_count[slot] = hit_count[old]
    return new_keys, shift - 1, new_sum, new_count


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
    data = np.ascontiguousarray(shadow_map.data, dtype=np.float32)
    eye = np.asarray(light.position, dtype=np.float64)
    origin = np.asarray(grid.origin, dtype=np.float64)
    # Room for a seed per 16 pixels at the start (about one per 6 lit pixels at 3 pixels per voxel, and under half
    # the map is lit); the table doubles when needed, so this only saves clearing and scanning unused slots.
    bits = max(int(data.shape[0] * data.shape[1] // 16).bit_length(), 10)
    keys, shift = np.full(1 << bits, -1, dtype=np.int64), 64 - bits
    weight_sum, hit_count = np.zeros(1 << bits), np.zeros(1 << bits, dtype=np.int64)
    pixel, used = 0, 0
    while True:
        pixel, used, _ = _bin_hits(data, pixel, light.kind == "point", eye, grid.occupancy, origin,
                                   float(grid.voxel_size), keys, shift, weight_sum, hit_count, used)
        if pixel == data.shape[0] * data.shape[1]:
            break
        keys, shift, weight_sum, hit_count = _grown_table(keys, shift, weight_sum, hit_count)
    filled = np.flatnonzero(keys >= 0)
    filled = filled[np.argsort(keys[filled])]
    voxel_index, hits = keys[filled], hit_count[filled]
    factor = weight_sum[filled] / hits
    return Seeds(voxel_index, factor, factor[:, None] * light.rgb_intensity, hits)
