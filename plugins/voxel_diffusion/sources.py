"""Point sources onto voxels and voxel values at points: one sparse matrix of trilinear weights, both ways.

The shadow map's hits are points; the finite volumes are cells. Each point
is shared among the occupied cells of the eight voxels around it by
trilinear weights renormalised over those cells, so no power is lost; the
transpose of the same weights reads a per-cell field (the exitance of the
open cells) at the scene mesh's vertices.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from plugins.voxel_diffusion.fvm import check_occupancy


def cell_index(occupancy: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The unknown's number of every occupied voxel (C order), -1 elsewhere, ``(nx, ny, nz)``."""
    grid = check_occupancy(occupancy)
    index = np.full(grid.shape, -1, dtype=np.int64)
    index[grid] = np.arange(int(np.count_nonzero(grid)))
    return index


def nearest_cells(index: NDArray[np.int64], among: NDArray[np.bool_] | None = None) -> tuple[Any, NDArray[np.int64]]:
    """A k-d tree over the grid coordinates of the numbered voxels (or of those in ``among``), and their numbers.

    :func:`trilinear_weights` sends a point with no numbered voxel around it
    to the nearest one. A caller that keeps this pair across frames, built
    over the open cells only (a point off the surface is nearest to one of
    those), saves building a tree over the whole object each time.
    """
    from scipy.spatial import cKDTree

    chosen = index >= 0 if among is None else among & (index >= 0)
    coordinates = np.argwhere(chosen)
    return cKDTree(coordinates.astype(np.float64)), index[tuple(coordinates.T)]


def trilinear_weights(
    index: NDArray[np.int64], *, origin: NDArray[np.floating], voxel_size: float, points: NDArray[np.floating],
    nearest: tuple[Any, NDArray[np.int64]] | None = None,
) -> sp.csr_matrix:
    """``(k, n)`` weights of the cells around ``points``: trilinear over the numbered voxels, renormalised.

    ``index`` numbers the cells that count (:func:`cell_index`; -1 for the
    others). Each row sums to 1: the numbered voxels among the eight around
    the point share it by trilinear weights, and a point with none of them
    around it goes to the nearest numbered voxel (of ``nearest``, from
    :func:`nearest_cells`, if given). The same matrix spreads
    point sources onto cells (its transpose) and reads cell values at points.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.sources import cell_index, trilinear_weights
    >>> index = cell_index(np.array([True, True, False]).reshape(3, 1, 1))
    >>> trilinear_weights(index, origin=np.zeros(3), voxel_size=1.0, points=np.array([[0.25, 0, 0]])).toarray()
    array([[0.75, 0.25]])
    """
    shape = np.asarray(index.shape)
    n = int(index.max()) + 1
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    local = (points - np.asarray(origin, dtype=np.float64)) / float(voxel_size)
    base = np.floor(local).astype(np.int64)
    frac = local - base
    cells = np.empty((len(points), 8), dtype=np.int64)
    weights = np.empty((len(points), 8))
    for corner_number, corner in enumerate(np.ndindex(2, 2, 2)):
        ijk = base + np.asarray(corner)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        clipped = np.clip(ijk, 0, shape - 1)
        cell = np.where(inside, index[clipped[:, 0], clipped[:, 1], clipped[:, 2]], -1)
        cells[:, corner_number] = cell
        weight = np.prod(np.where(np.asarray(corner) == 1, frac, 1.0 - frac), axis=1)
        weights[:, corner_number] = np.where(cell >= 0, np.clip(weight, 0.0, 1.0), 0.0)
    total = weights.sum(axis=1)
    stray = total <= 1e-12
    if stray.any():
        tree, numbers = nearest_cells(index) if nearest is None else nearest
        _, closest = tree.query(local[stray])
        cells[stray, 0] = numbers[closest]
        weights[stray, 0], total[stray] = 1.0, 1.0
        weights[stray, 1:] = 0.0
    used = weights > 0
    rows = np.nonzero(used)[0]
    return sp.csr_matrix(((weights / total[:, None])[used], (rows, cells[used])), shape=(len(points), n))


@numba.njit(cache=True, nogil=True)
def _trilinear_deposit(index: NDArray[np.int64], local: NDArray[np.float64], power: NDArray[np.float64],
                       out: NDArray[np.float64]) -> NDArray[np.bool_]:  # pragma: no cover
    """Add each point's power to the numbered cells around it (the weights of :func:`trilinear_weights`).

    ``local`` are the points in voxel units from the grid's origin. Returns
    which points had no numbered cell around them (the caller sends those
    to the nearest one).
    """
    nx, ny, nz = index.shape
    channels = power.shape[1]
    stray = np.zeros(local.shape[0], dtype=np.bool_)
    cells = np.empty(8, dtype=np.int64)
    weights = np.empty(8)
    for point in range(local.shape[0]):
        x, y, z = local[point, 0], local[point, 1], local[point, 2]
        bx, by, bz = int(np.floor(x)), int(np.floor(y)), int(np.floor(z))
        fx, fy, fz = x - bx, y - by, z - bz
        total = 0.0
        for corner in range(8):
            ox, oy, oz = (corner >> 2) & 1, (corner >> 1) & 1, corner & 1
            i, j, k = bx + ox, by + oy, bz + oz
            cells[corner] = -1
            weights[corner] = 0.0
            if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz and index[i, j, k] >= 0:
                weight = (fx if ox else 1.0 - fx) * (fy if oy else 1.0 - fy) * (fz if oz else 1.0 - fz)
                cells[corner] = index[i, j, k]
                weights[corner] = min(max(weight, 0.0), 1.0)
                total += weights[corner]
        if total <= 1e-12:
            stray[point] = True
            continue
        for corner in range(8):
            if cells[corner] >= 0 and weights[corner] > 0.0:
                for c in range(channels):
                    out[cells[corner], c] += weights[corner] / total * power[point, c]
    return stray


def deposit(
    occupancy: NDArray[np.bool_],
    *,
    origin: NDArray[np.floating],
    voxel_size: float,
    points: NDArray[np.floating],
    power: NDArray[np.floating],
    index: NDArray[np.int64] | None = None,
    nearest: tuple[Any, NDArray[np.int64]] | None = None,
) -> NDArray[np.float64]:
    """Point sources of ``power`` ``(k, C)`` (W) at ``points`` ``(k, 3)`` (mm) as the source P per occupied voxel.

    Each point's power is shared among the occupied voxels of the eight
    around it by trilinear weights, renormalised over those that are
    occupied; a point with no occupied voxel among them goes to the nearest
    occupied voxel (:func:`trilinear_weights`). No power is lost or invented:
    the result sums to ``power.sum(axis=0)``. ``index`` is
    :func:`cell_index` of ``occupancy`` and ``nearest`` :func:`nearest_cells`, if the caller keeps them.

    Returns
    -------
    numpy.ndarray
        ``(n, C)`` in the C order of the occupied voxels.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.sources import deposit
    >>> grid = np.zeros((3, 1, 1), dtype=bool); grid[:2] = True
    >>> deposit(grid, origin=np.zeros(3), voxel_size=1.0, points=np.array([[0.25, 0, 0], [1.5, 0, 0]]),
    ...         power=np.array([[1.0], [2.0]]))
    array([[0.75],
           [2.25]])
    """
    numbers = cell_index(occupancy) if index is None else index
    power = np.asarray(power, dtype=np.float64)
    power = power[:, None] if power.ndim == 1 else power
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    source = np.zeros((int(numbers.max()) + 1, power.shape[1]))
    if len(points) == 0:
        return source
    local = (points - np.asarray(origin, dtype=np.float64)) / float(voxel_size)
    stray = _trilinear_deposit(numbers, local, np.ascontiguousarray(power), source)
    if stray.any():
        tree, cell_numbers = nearest_cells(numbers) if nearest is None else nearest
        _, closest = tree.query(local[stray])
        np.add.at(source, cell_numbers[closest], power[stray])
    return source
