"""The CUDA kernels of the seed sum (:mod:`sss_core.backends.gpu.seed_sum`), each the numba one of :mod:`sss_core.shading.seed_sum`.

One thread per seed (``near_sum``, ``splat``: atomic sums), per node
(``blur_axis``, ``accumulate``, ``interpolate_nodes``) or per voxel
(``interpolate_points``); the arithmetic per value is the numba kernels'.
"""

from __future__ import annotations

import math

from numba import cuda

_CACHE = True


@cuda.jit(device=True)
def _cell(x: float, nodes: int) -> tuple[int, float]:
    """The lower node of the cell holding x along one axis (kept inside the grid) and x's offset from it."""
    i = min(max(int(math.floor(x)), 0), nodes - 2)
    return i, x - i


@cuda.jit(cache=_CACHE)
def near_sum(seed_ijk, flux, position, offsets, table, out):
    """``out[c, position[v]] += flux[s] · table[c, o]`` for seed s's every offset o with v = s + o a shaded voxel."""
    s = cuda.grid(1)
    if s >= seed_ijk.shape[0]:
        return
    nx, ny, nz = position.shape
    i, j, k = seed_ijk[s, 0], seed_ijk[s, 1], seed_ijk[s, 2]
    phi = flux[s]
    for o in range(offsets.shape[0]):
        a = i + offsets[o, 0]
        b = j + offsets[o, 1]
        c = k + offsets[o, 2]
        if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
            continue
        p = position[a, b, c]
        if p < 0:
            continue
        for ch in range(table.shape[0]):
            cuda.atomic.add(out, (ch, p), phi * table[ch, o])


@cuda.jit(cache=_CACHE)
def splat(points, flux, grid):
    """Add each point's flux to its 8 surrounding nodes of ``grid`` with trilinear weights (points in node units)."""
    s = cuda.grid(1)
    if s >= points.shape[0]:
        return
    i, fx = _cell(points[s, 0], grid.shape[0])
    j, fy = _cell(points[s, 1], grid.shape[1])
    k, fz = _cell(points[s, 2], grid.shape[2])
    for a in range(2):
        wa = fx if a else 1.0 - fx
        for b in range(2):
            wb = fy if b else 1.0 - fy
            for c in range(2):
                wc = fz if c else 1.0 - fz
                cuda.atomic.add(grid, (i + a, j + b, k + c), flux[s] * wa * wb * wc)


@cuda.jit(cache=_CACHE)
def blur_axis(source, out, taps, axis):
    """``out`` = ``source`` convolved with ``taps`` (odd length, centred) along ``axis``, zero outside; a node a thread."""
    u = cuda.grid(1)
    nx, ny, nz = source.shape
    if u >= nx * ny * nz:
        return
    i = u // (ny * nz)
    j = (u // nz) % ny
    k = u % nz
    half = (taps.shape[0] - 1) // 2
    total = 0.0
    if axis == 0:
        for t in range(max(-half, -i), min(half, nx - 1 - i) + 1):
            total += taps[t + half] * source[i + t, j, k]
    elif axis == 1:
        for t in range(max(-half, -j), min(half, ny - 1 - j) + 1):
            total += taps[t + half] * source[i, j + t, k]
    else:
        for t in range(max(-half, -k), min(half, nz - 1 - k) + 1):
            total += taps[t + half] * source[i, j, k + t]
    out[i, j, k] = total


@cuda.jit(cache=_CACHE)
def accumulate(field, weight, out):
    """``out[c] += weight[c] · field`` for each channel c, a node a thread."""
    u = cuda.grid(1)
    nx, ny, nz = field.shape
    if u >= nx * ny * nz:
        return
    i = u // (ny * nz)
    j = (u // nz) % ny
    k = u % nz
    for c in range(weight.shape[0]):
        out[c, i, j, k] += weight[c] * field[i, j, k]


@cuda.jit(device=True)
def _trilinear(field, ch, x, y, z):
    """``field[ch]`` read trilinearly at (x, y, z) in node units, extended linearly beyond the last cell."""
    i, fx = _cell(x, field.shape[1])
    j, fy = _cell(y, field.shape[2])
    k, fz = _cell(z, field.shape[3])
    value = 0.0
    for a in range(2):
        wa = fx if a else 1.0 - fx
        for b in range(2):
            wb = fy if b else 1.0 - fy
            for c in range(2):
                wc = fz if c else 1.0 - fz
                value += wa * wb * wc * field[ch, i + a, j + b, k + c]
    return value


@cuda.jit(cache=_CACHE)
def interpolate_points(field, points, out):
    """``out[c, p] += field[c](points[p])`` for each channel (points in node units)."""
    p = cuda.grid(1)
    if p >= points.shape[0]:
        return
    for ch in range(field.shape[0]):
        out[ch, p] += _trilinear(field, ch, points[p, 0], points[p, 1], points[p, 2])


@cuda.jit(cache=_CACHE)
def interpolate_nodes(field, out):
    """``out[c]`` at each node n of the next finer grid += ``field[c]`` at n/2 + 1/2, its place in the coarser one."""
    u = cuda.grid(1)
    nx, ny, nz = out.shape[1], out.shape[2], out.shape[3]
    if u >= nx * ny * nz:
        return
    i = u // (ny * nz)
    j = (u // nz) % ny
    k = u % nz
    for ch in range(field.shape[0]):
        out[ch, i, j, k] += _trilinear(field, ch, i / 2.0 + 0.5, j / 2.0 + 0.5, k / 2.0 + 0.5)
