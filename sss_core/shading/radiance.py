"""Radiance from optical depth, its value at mesh vertices, and tone mapping for display.

L(v) = I · exp(−D(v)) per channel: the light carried by the most contributing
path into voxel v. At a mesh vertex the value is the trilinear interpolation of
the eight surrounding voxel centres, using only the occupied (and reached) ones
and renormalizing their weights, so the empty space outside does not darken the
surface; a vertex with no such voxel around it takes its nearest reached voxel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.geometry.voxelize import VoxelGrid


def radiance_field(optical_depth: NDArray[np.float64], intensity: NDArray[np.floating]) -> NDArray[np.float64]:
    """I · exp(−D) per voxel and channel; 0 where D is inf.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.radiance import radiance_field
    >>> radiance_field(np.array([[0.0, np.log(2.0), np.inf]]), np.array([1.0, 1.0, 1.0]))
    array([[1. , 0.5, 0. ]])
    """
    return np.asarray(intensity, dtype=np.float64) * np.exp(-np.asarray(optical_depth))


def sample_at_points(
    grid: VoxelGrid, field: NDArray[np.float64], points: NDArray[np.floating], *,
    valid: NDArray[np.bool_] | None = None, nearest: bool = True,
) -> NDArray[np.float64]:
    """Interpolate a per-voxel field ``(nx, ny, nz, C)`` at points, using only ``valid`` voxels.

    ``valid`` defaults to the occupied voxels. Points with no valid voxel among
    their eight neighbours take the value of the nearest valid voxel centre, or
    0 when ``nearest`` is False.
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    if valid is None:
        valid = grid.occupancy
    shape = np.asarray(grid.shape)
    n_channels = field.shape[-1]
    flat = field.reshape(-1, n_channels)
    local = (points - grid.origin) / grid.voxel_size
    base = np.clip(np.floor(local).astype(np.int64), 0, shape - 2)
    frac = np.clip(local - base, 0.0, 1.0)
    total = np.zeros((len(points), n_channels))
    weight_sum = np.zeros(len(points))
    for corner in np.ndindex(2, 2, 2):
        ijk = base + corner
        w = np.prod(np.where(corner, frac, 1.0 - frac), axis=1)
        ok = valid[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        w = np.where(ok, w, 0.0)
        linear = np.ravel_multi_index((ijk[:, 0], ijk[:, 1], ijk[:, 2]), grid.shape)
        values = flat[linear]
        total += w[:, None] * np.where(ok[:, None], values, 0.0)
        weight_sum += w
    out = np.zeros_like(total)
    has = weight_sum > 1e-12
    out[has] = total[has] / weight_sum[has, None]
    if nearest and (~has).any() and valid.any():
        valid_index = np.flatnonzero(valid)
        tree = cKDTree(grid.centres(valid_index))
        _, nearest = tree.query(points[~has])
        out[~has] = flat[valid_index[nearest]]
    return out


@numba.njit(cache=True, nogil=True)
def _nearest_reached_nearby(
    points: NDArray[np.float64],
    depth: NDArray[np.float64],
    occupancy: NDArray[np.bool_],
    origin: NDArray[np.float64],
    voxel_size: float,
    intensity: NDArray[np.float64],
    out: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """I·exp(−D) of the nearest reached voxel centre within two voxels, for points with no reached corner.

    Returns the points that found none there either.
    """
    n_channels, nx, ny, nz = depth.shape
    missing = np.zeros(points.shape[0], dtype=np.bool_)
    for p in range(points.shape[0]):
        fx = (points[p, 0] - origin[0]) / voxel_size
        fy = (points[p, 1] - origin[1]) / voxel_size
        fz = (points[p, 2] - origin[2]) / voxel_size
        # No reached corner: the nearest reached voxel centre within two voxels.
        best = np.inf
        bi, bj, bk = -1, -1, -1
        ic, jc, kc = int(np.floor(fx + 0.5)), int(np.floor(fy + 0.5)), int(np.floor(fz + 0.5))
        for i in range(max(ic - 2, 0), min(ic + 3, nx)):
            for j in range(max(jc - 2, 0), min(jc + 3, ny)):
                for k in range(max(kc - 2, 0), min(kc + 3, nz)):
                    if occupancy[i, j, k] and np.isfinite(depth[0, i, j, k]):
                        d2 = (i - fx) ** 2 + (j - fy) ** 2 + (k - fz) ** 2
                        if d2 < best:
                            best, bi, bj, bk = d2, i, j, k
        if bi >= 0:
            for c in range(n_channels):
                out[p, c] = intensity[c] * np.exp(-depth[c, bi, bj, bk])
        else:
            missing[p] = True
    return missing


@numba.njit(cache=True, nogil=True)
def _reached_outline(occupancy: NDArray[np.bool_], depth: NDArray[np.float64]) -> NDArray[np.int64]:
    """C-order linear indices of the reached voxels with a face neighbour that is not reached.

    The nearest reached voxel centre to a point more than 1.5 voxels from
    every reached one is always such a voxel: from any other, a step along
    the axis of the largest offset to the point is both reached and nearer.
    """
    nx, ny, nz = occupancy.shape
    found = np.empty(occupancy.size, dtype=np.int64)
    count = 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if not (occupancy[i, j, k] and np.isfinite(depth[0, i, j, k])):
                    continue
                outline = i == 0 or j == 0 or k == 0 or i == nx - 1 or j == ny - 1 or k == nz - 1
                if not outline:
                    for di, dj, dk in ((-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)):
                        a, b, c = i + di, j + dj, k + dk
                        if not (occupancy[a, b, c] and np.isfinite(depth[0, a, b, c])):
                            outline = True
                            break
                if outline:
                    found[count] = (i * ny + j) * nz + k
                    count += 1
    return found[:count].copy()


@dataclass(frozen=True, eq=False)
class VertexSampler:
    """Where each vertex of a mesh reads a grid's fields: its eight corner voxels, with their trilinear weights.

    It depends on the grid and the vertices only, so a light change reuses it
    and evaluates I·exp(−D) once per corner voxel (``voxels``) instead of
    once per vertex and corner: the exponentials were most of the shading.

    Attributes
    ----------
    points : numpy.ndarray
        ``(P, 3)`` float64 vertices (mm).
    voxels : numpy.ndarray
        ``(U,)`` flat indices of the occupied voxels that are a corner of some vertex.
    corner : numpy.ndarray
        ``(P, 8)`` int32 position in ``voxels`` of each corner; -1 where the corner is empty.
    weight : numpy.ndarray
        ``(P, 8)`` float64 trilinear weight of each corner.
    """

    points: NDArray[np.float64]
    voxels: NDArray[np.int64]
    corner: NDArray[np.int32]
    weight: NDArray[np.float64]


def vertex_sampler(grid: VoxelGrid, vertices: NDArray[np.floating]) -> VertexSampler:
    """The :class:`VertexSampler` of ``vertices`` on ``grid``.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.shading.radiance import vertex_sampler
    >>> from sss_core.geometry.voxelize import solid_voxelize
    >>> grid = solid_voxelize(load_box(), resolution=8)
    >>> sampler = vertex_sampler(grid, grid.centres(np.flatnonzero(grid.occupancy))[:3])
    >>> sampler.corner.shape, bool(np.allclose(sampler.weight.sum(axis=1), 1.0))
    ((3, 8), True)
    """
    points: NDArray[np.float64] = np.ascontiguousarray(vertices, dtype=np.float64)
    corner = np.empty((len(points), 8), dtype=np.int32)
    weight = np.empty((len(points), 8))
    voxels = _corner_voxels(points, grid.occupancy, np.asarray(grid.origin, dtype=np.float64), float(grid.voxel_size),
                            corner, weight)
    # In memory order, so that reading D at them walks the field forwards instead of in the mesh's vertex order.
    order = np.argsort(voxels)
    position = np.empty(len(voxels) + 1, dtype=np.int32)
    position[order] = np.arange(len(voxels), dtype=np.int32)
    position[-1] = -1  # an empty corner (-1) stays -1
    return VertexSampler(points, voxels[order], position[corner], weight)


@numba.njit(cache=True, nogil=True)
def _corner_voxels(points: NDArray[np.float64], occupancy: NDArray[np.bool_], origin: NDArray[np.float64],
                   voxel_size: float, corner: NDArray[np.int32], weight: NDArray[np.float64]) -> NDArray[np.int64]:
    """Fill each point's corners and their trilinear weights (clamped to the grid); return the corner voxels."""
    nx, ny, nz = occupancy.shape
    position = np.full(occupancy.size, -1, dtype=np.int32)
    voxels = np.empty(min(8 * points.shape[0], occupancy.size), dtype=np.int64)
    used = 0
    for p in range(points.shape[0]):
        fx = (points[p, 0] - origin[0]) / voxel_size
        fy = (points[p, 1] - origin[1]) / voxel_size
        fz = (points[p, 2] - origin[2]) / voxel_size
        i0 = min(max(int(np.floor(fx)), 0), nx - 2)
        j0 = min(max(int(np.floor(fy)), 0), ny - 2)
        k0 = min(max(int(np.floor(fz)), 0), nz - 2)
        tx = min(max(fx - i0, 0.0), 1.0)
        ty = min(max(fy - j0, 0.0), 1.0)
        tz = min(max(fz - k0, 0.0), 1.0)
        slot = 0
        for di in range(2):
            wx = tx if di else 1.0 - tx
            for dj in range(2):
                wy = ty if dj else 1.0 - ty
                for dk in range(2):
                    wz = tz if dk else 1.0 - tz
                    i, j, k = i0 + di, j0 + dj, k0 + dk
                    weight[p, slot] = wx * wy * wz
                    corner[p, slot] = -1
                    if occupancy[i, j, k]:
                        flat = (i * ny + j) * nz + k
                        if position[flat] < 0:
                            position[flat] = used
                            voxels[used] = flat
                            used += 1
                        corner[p, slot] = position[flat]
                    slot += 1
    return voxels[:used].copy()


@numba.njit(cache=True, nogil=True)
def _gather(depth: NDArray[np.float64], voxels: NDArray[np.int64]) -> NDArray[np.float64]:
    """``depth[:, voxels]`` (C, U), as one contiguous array."""
    out = np.empty((depth.shape[0], voxels.shape[0]))
    for c in range(depth.shape[0]):
        for u in range(voxels.shape[0]):
            out[c, u] = depth[c, np.uint64(voxels[u])]
    return out


@numba.njit(cache=True, nogil=True)
def _weighted_corners(radiance: NDArray[np.float64], reached: NDArray[np.bool_], corner: NDArray[np.int32],
                      weight: NDArray[np.float64], out: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Each point's trilinear mean of ``radiance`` ``(C, U)`` over its reached corners; returns those with none."""
    n_channels = radiance.shape[0]
    missing = np.zeros(corner.shape[0], dtype=np.bool_)
    for p in range(corner.shape[0]):
        total_w = 0.0
        for c in range(n_channels):
            out[p, c] = 0.0
        for slot in range(8):
            u = corner[p, slot]
            if u < 0 or not reached[u]:
                continue
            w = weight[p, slot]
            total_w += w
            for c in range(n_channels):
                out[p, c] += w * radiance[c, u]
        if total_w > 1e-12:
            for c in range(n_channels):
                out[p, c] /= total_w
        else:
            missing[p] = True
    return missing


def _sampled_radiance(depth: NDArray[np.float64], voxels: NDArray[np.int64], corner: NDArray[np.int32],
                      weight: NDArray[np.float64], intensity: NDArray[np.float64],
                      out: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Trilinear I·exp(−D) over each point's reached occupied corners; returns the points that found none.

    The exponentials are numpy's, over one gathered array: its vector exp
    took 0.15 ms for the bunny's 130,000 corner values at R=128, where numba's
    scalar one in the loop took about 1.2 ms.
    """
    gathered = _gather(depth, voxels)
    reached = np.isfinite(gathered[0])
    np.negative(gathered, out=gathered)
    np.exp(gathered, out=gathered)
    gathered *= intensity[:, None]
    return _weighted_corners(gathered, reached, corner, weight, out)


def vertex_radiance(
    grid: VoxelGrid, depth_by_channel: NDArray[np.float64], intensity: NDArray[np.floating],
    vertices: NDArray[np.floating], *, sampler: VertexSampler | None = None,
) -> NDArray[np.float64]:
    """Per-vertex radiance ``(n, C)`` from the optical depth ``(C, nx, ny, nz)`` (see the module doc).

    ``sampler`` is :func:`vertex_sampler` of these vertices on this grid,
    made here when not given (keep it across light changes).
    Vertices with no reached voxel within two voxels (a part of the object
    that no light path reaches, such as a blob hidden behind another) take the
    radiance of the nearest reached voxel centre, found among the outline of
    the reached region only, so neither the whole radiance field nor a tree of
    every reached voxel is built.
    """
    if sampler is None:
        sampler = vertex_sampler(grid, vertices)
    points = sampler.points
    rgb: NDArray[np.float64] = np.asarray(intensity, dtype=np.float64)
    n_channels = depth_by_channel.shape[0]
    out = np.zeros((len(points), n_channels))
    flat = depth_by_channel.reshape(n_channels, -1)
    missing = _sampled_radiance(flat, sampler.voxels, sampler.corner, sampler.weight, rgb, out)
    if missing.any():
        # No reached corner: the nearest reached voxel centre within two voxels, else the reached region's outline.
        part = np.zeros((int(missing.sum()), n_channels))
        still = _nearest_reached_nearby(np.ascontiguousarray(points[missing]), depth_by_channel, grid.occupancy,
                                    grid.origin, grid.voxel_size, rgb, part)
        out[missing] = part
        missing[np.flatnonzero(missing)[~still]] = False
    if missing.any():
        from scipy.spatial import cKDTree

        outline = _reached_outline(grid.occupancy, depth_by_channel)
        if len(outline):
            _, nearest = cKDTree(grid.centres(outline)).query(points[missing])
            depth = depth_by_channel.reshape(depth_by_channel.shape[0], -1)[:, outline[nearest]]
            out[missing] = radiance_field(depth.T, rgb)
    return out


def tone_map(linear: NDArray[np.floating], *, exposure: float = 0.0) -> NDArray[np.uint8]:
    """Linear radiance to 8-bit sRGB: scale by 2**exposure, clip, sRGB transfer curve.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.radiance import tone_map
    >>> tone_map(np.array([0.0, 0.0031308, 0.5, 1.0, 4.0]))
    array([  0,  10, 188, 255, 255], dtype=uint8)
    """
    x = np.clip(np.asarray(linear, dtype=np.float64) * 2.0**exposure, 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.round(srgb * 255.0).astype(np.uint8)
