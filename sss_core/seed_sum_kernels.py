"""The numba kernels of the seed sum (:mod:`sss_core.seed_sum` holds the method and its derivation).

``near_sum`` adds the exact short-range table around every seed; ``splat``,
``blur_axis`` and ``accumulate`` put the seeds' flux on a coarser grid, blur
it with a Gaussian and add it to that grid's channels with their weights;
``interpolate_add`` reads a grid's channels trilinearly at given points: the
next finer grid's nodes, or the voxels.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True, parallel=True)
def near_sum(seed_ijk: NDArray[np.int64], flux: NDArray[np.float64], position: NDArray[np.int32],
             offsets: NDArray[np.int64], table: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out[c, position[v]] += flux[s] · table[c, o]`` for every seed s and offset o with v = s + o a shaded voxel.

    The seeds are split in two halves, each a thread's, added into its own copy of ``out``.
    """
    nx, ny, nz = position.shape
    n_channels = table.shape[0]
    n_seeds = seed_ijk.shape[0]
    parts = np.zeros((2, n_channels, out.shape[1]))
    for part in numba.prange(2):
        mine = parts[part]
        for s in range(part * n_seeds // 2, (part + 1) * n_seeds // 2):
            i, j, k = seed_ijk[s, 0], seed_ijk[s, 1], seed_ijk[s, 2]
            phi = flux[s]
            for o in range(offsets.shape[0]):
                a, b, c = i + offsets[o, 0], j + offsets[o, 1], k + offsets[o, 2]
                if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                    continue
                p = position[a, b, c]
                if p < 0:
                    continue
                for ch in range(n_channels):
                    mine[ch, p] += phi * table[ch, o]
    for ch in range(n_channels):
        for p in range(out.shape[1]):
            out[ch, p] += parts[0, ch, p] + parts[1, ch, p]


@numba.njit(cache=True, nogil=True, inline="always")
def _cell(x: float, nodes: int) -> tuple[int, float]:
    """The lower node of the cell holding x along one axis (kept inside the grid) and x's offset from it."""
    i = min(max(int(np.floor(x)), 0), nodes - 2)
    return i, x - i


@numba.njit(cache=True, nogil=True)
def splat(points: NDArray[np.float64], flux: NDArray[np.float64], grid: NDArray[np.float64]) -> None:
    """Add each point's flux to its 8 surrounding nodes of ``grid`` with trilinear weights (points in node units)."""
    for s in range(points.shape[0]):
        i, fx = _cell(points[s, 0], grid.shape[0])
        j, fy = _cell(points[s, 1], grid.shape[1])
        k, fz = _cell(points[s, 2], grid.shape[2])
        for a in range(2):
            wa = fx if a else 1.0 - fx
            for b in range(2):
                wb = fy if b else 1.0 - fy
                for c in range(2):
                    wc = fz if c else 1.0 - fz
                    grid[i + a, j + b, k + c] += flux[s] * wa * wb * wc


@numba.njit(cache=True, nogil=True, parallel=True)
def blur_axis(source: NDArray[np.float64], out: NDArray[np.float64], taps: NDArray[np.float64], axis: int) -> None:
    """``out`` = ``source`` convolved with ``taps`` (odd length, centred) along ``axis``, zero outside; slabs of x a thread."""
    nx, ny, nz = source.shape
    half = (taps.shape[0] - 1) // 2
    for slab in numba.prange(nx):
        i = np.int64(slab)  # signed: i + t below with t < 0
        for j in range(ny):
            for k in range(nz):
                out[i, j, k] = 0.0
            if axis == 0:
                for t in range(max(-half, -i), min(half, nx - 1 - i) + 1):
                    w = taps[t + half]
                    for k in range(nz):
                        out[i, j, k] += w * source[i + t, j, k]
            elif axis == 1:
                for t in range(max(-half, -j), min(half, ny - 1 - j) + 1):
                    w = taps[t + half]
                    for k in range(nz):
                        out[i, j, k] += w * source[i, j + t, k]
            else:
                for t in range(-half, half + 1):
                    w = taps[t + half]
                    for k in range(max(0, -t), min(nz, nz - t)):
                        out[i, j, k] += w * source[i, j, k + t]


@numba.njit(cache=True, nogil=True)
def accumulate(field: NDArray[np.float64], weight: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out[c] += weight[c] · field`` for each channel c."""
    flat = field.reshape(-1)
    for c in range(weight.shape[0]):
        target = out[c].reshape(-1)
        w = weight[c]
        for u in range(flat.shape[0]):
            target[u] += w * flat[u]


@numba.njit(cache=True, nogil=True)
def interpolate_add(field: NDArray[np.float64], points: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out[c, p] += field[c](points[p])``, each channel of ``field`` read trilinearly (points in node units).

    A point beyond the last cell is read from it, extended linearly: a finer grid's outermost nodes, which
    only a voxel's zero weight reaches, can lie there.
    """
    n_channels = field.shape[0]
    for p in range(points.shape[0]):
        i, fx = _cell(points[p, 0], field.shape[1])
        j, fy = _cell(points[p, 1], field.shape[2])
        k, fz = _cell(points[p, 2], field.shape[3])
        for ch in range(n_channels):
            value = 0.0
            for a in range(2):
                wa = fx if a else 1.0 - fx
                for b in range(2):
                    wb = fy if b else 1.0 - fy
                    for c in range(2):
                        wc = fz if c else 1.0 - fz
                        value += wa * wb * wc * field[ch, i + a, j + b, k + c]
            out[ch, p] += value
