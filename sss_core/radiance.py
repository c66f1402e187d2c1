"""Radiance from optical depth, its value at mesh vertices, and tone mapping for display.

L(v) = I · exp(−D(v)) per channel: the light carried by the most contributing
path into voxel v. At a mesh vertex the value is the trilinear interpolation of
the eight surrounding voxel centres, using only the occupied (and reached) ones
and renormalizing their weights, so the empty space outside does not darken the
surface; a vertex with no such voxel around it takes its nearest reached voxel.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sss_core.voxelize import VoxelGrid


def radiance_field(optical_depth: NDArray[np.float64], intensity: NDArray[np.floating]) -> NDArray[np.float64]:
    """I · exp(−D) per voxel and channel; 0 where D is inf.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.radiance import radiance_field
    >>> radiance_field(np.array([[0.0, np.log(2.0), np.inf]]), np.array([1.0, 1.0, 1.0]))
    array([[1. , 0.5, 0. ]])
    """
    return np.asarray(intensity, dtype=np.float64) * np.exp(-np.asarray(optical_depth))


def sample_at_points(
    grid: VoxelGrid, field: NDArray[np.float64], points: NDArray[np.floating], *, valid: NDArray[np.bool_] | None = None
) -> NDArray[np.float64]:
    """Interpolate a per-voxel field ``(nx, ny, nz, C)`` at points, using only ``valid`` voxels.

    ``valid`` defaults to the occupied voxels. Points with no valid voxel among
    their eight neighbours take the value of the nearest valid voxel centre.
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
    if (~has).any() and valid.any():
        valid_index = np.flatnonzero(valid)
        tree = cKDTree(grid.centres(valid_index))
        _, nearest = tree.query(points[~has])
        out[~has] = flat[valid_index[nearest]]
    return out


def vertex_radiance(grid: VoxelGrid, radiance: NDArray[np.float64], vertices: NDArray[np.floating]) -> NDArray[np.float64]:
    """Per-vertex radiance ``(n, 3)`` interpolated from the reached occupied voxels."""
    reached = grid.occupancy & np.any(radiance > 0, axis=-1)
    if not reached.any():
        return np.zeros((len(vertices), radiance.shape[-1]))
    return sample_at_points(grid, radiance, vertices, valid=reached)


def tone_map(linear: NDArray[np.floating], *, exposure: float = 0.0) -> NDArray[np.uint8]:
    """Linear radiance to 8-bit sRGB: scale by 2**exposure, clip, sRGB transfer curve.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.radiance import tone_map
    >>> tone_map(np.array([0.0, 0.0031308, 0.5, 1.0, 4.0]))
    array([  0,  10, 188, 255, 255], dtype=uint8)
    """
    x = np.clip(np.asarray(linear, dtype=np.float64) * 2.0**exposure, 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.round(srgb * 255.0).astype(np.uint8)
