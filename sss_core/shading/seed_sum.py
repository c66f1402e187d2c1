"""The light of every seed summed at every voxel: the dipole's exitance on the voxel grid, in milliseconds.

The ``spreading`` model (:mod:`sss_core.shading.spreading`) needs, at each shaded
voxel v, the sum over all lit seeds s of the light each one's flux Φ_s
brings there by diffusion along the surface::

    M(v) = Σ_s Φ_s K(|x_v − x_s|),      K = R_d(r), the dipole's profile (Jensen et al. 2001, eq. 4),   (1)

which the single best path cannot give (issue 10: summing every seed's
profile is what brings the picture's contrast to the reference's). Directly,
(1) costs seeds × voxels (14,000 × 54,000 on the bunny at R=128: a second).
Because the kernel depends on the offset only, (1) is a convolution of the
seeds' flux with K, and it is computed in three parts:

**Near.** Within 3 voxels (123 offsets), K is tabulated per offset and added
seed by seed: the table holds ``K(|o| h)`` minus what the far part below already
gives there, so the sum is exact at these offsets whatever the far part does.
The seed's own voxel holds the dipole's reflectance within a disc of one
voxel's area (:func:`sss_core.medium.optics.dipole_disc_reflectance`) spread over
that area: a point's own neighbourhood, not the profile's peak at r = 0.

**Far: a sum of Gaussians.** Beyond 3 voxels K is fitted, per channel, by
non-negative weights w_i of Gaussians exp(−r²/2σ_i²) with widths σ_i = 2.4 h ·
√2^i up to the grid's diagonal (non-negative least squares on the relative
error over r from 3 h until K falls to 10⁻⁶ of its value there; the fit is
within a few per cent where it matters, and the tests check the whole sum
against the direct one). Profiles as sums of Gaussians are d'Eon, Luebke and
Enderton's ("Efficient rendering of human skin", EGSR 2007); here each
Gaussian is the same for every channel, so the seeds' flux, which is one
number per seed (the colour is the light's), is blurred once per Gaussian and
only the weights differ between channels.

**A pyramid.** Gaussian i is blurred on a grid of spacing H = 2^ℓ h with
σ_i / H between 1.2 and 2.4 (ℓ ≥ 1): the seeds' flux is splatted on it
trilinearly, blurred by three 1-D passes, and read back trilinearly at the
voxels. Splatting and reading back each widen the Gaussian by a tent (variance
H²/6 per axis), so the blur's own width is sqrt(σ_i² − H²/3), and its taps are
scaled by σ_i/σ_blur so that the result is the Gaussian of width σ_i with
its peak value. The finest pyramid grid has an eighth of the voxels, so the
whole sum costs about as much as the near part.

References: H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A practical
model for subsurface light transport", SIGGRAPH 2001; E. d'Eon, D. Luebke,
E. Enderton, "Efficient rendering of human skin", EGSR 2007; H. W. Jensen,
J. Buhler, "A rapid hierarchical rendering technique for translucent
materials", SIGGRAPH 2002 (the sum over clustered samples this replaces).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from sss_core.medium.optics import dipole_disc_reflectance, dipole_profile

#: The near table's radius in voxels, and the narrowest Gaussian's width and their spacing.
NEAR_RADIUS = 3
FIRST_WIDTH = 2.4
WIDTH_RATIO = float(np.sqrt(2.0))


class SumPlan(NamedTuple):
    """What the sum needs for one material, voxel size and grid extent."""

    widths: NDArray[np.float64]  # (G,) σ_i, mm
    levels: NDArray[np.int64]  # (G,) the pyramid level ℓ of each Gaussian
    weights: NDArray[np.float64]  # (C, G) w_i per channel, mm⁻²
    offsets: NDArray[np.int64]  # (n, 3) the near table's offsets, voxels
    table: NDArray[np.float64]  # (C, n) exact K minus the Gaussians there, mm⁻²


def sum_plan(sigma_s_prime: tuple[float, ...], sigma_a: tuple[float, ...], voxel_size: float, extent_mm: float,
             A: float = 1.0) -> SumPlan:
    """The Gaussians, their weights and the near table for these coefficients (cached: a frame reuses it).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import dipole_profile
    >>> from sss_core.shading.seed_sum import sum_plan
    >>> plan = sum_plan((2.19,), (0.0021,), 0.4, 80.0)
    >>> r = np.array([2.0, 8.0, 30.0])  # mm, beyond the near table
    >>> fit = np.exp(-r[:, None] ** 2 / (2 * plan.widths ** 2)) @ plan.weights[0]
    >>> bool(np.all(np.abs(fit / dipole_profile(r, np.array([2.19]), np.array([0.0021]))[:, 0] - 1) < 0.1))
    True
    """
    return _plan(tuple(float(v) for v in sigma_s_prime), tuple(float(v) for v in sigma_a), float(voxel_size),
                 float(extent_mm), float(A))


@functools.lru_cache(maxsize=16)
def _plan(sigma_s_prime: tuple[float, ...], sigma_a: tuple[float, ...], h: float, extent: float, A: float) -> SumPlan:
    ss, sa = np.asarray(sigma_s_prime), np.asarray(sigma_a)
    count = max(1, int(np.ceil(np.log(max(extent, FIRST_WIDTH * h * 1.01) / (FIRST_WIDTH * h)) / np.log(WIDTH_RATIO))))
    widths = FIRST_WIDTH * h * WIDTH_RATIO ** np.arange(count)
    r = np.geomspace(NEAR_RADIUS * h, max(extent, NEAR_RADIUS * h * 2.0), 400)
    profile = dipole_profile(r, ss, sa, A=A)  # (400, C)
    basis = np.exp(-r[:, None] ** 2 / (2.0 * widths[None, :] ** 2))
    weights = np.zeros((len(ss), count))
    for c in range(len(ss)):
        k = profile[:, c]
        keep = k > k[0] * 1e-6
        weights[c], _ = nnls(basis[keep] / k[keep, None], np.ones(int(keep.sum())), maxiter=20 * count)
    span = np.arange(-NEAR_RADIUS, NEAR_RADIUS + 1)
    cube = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = cube[np.sum(cube**2, axis=1) <= NEAR_RADIUS**2]
    r = h * np.sqrt(np.sum(offsets**2, axis=1))
    exact = dipole_profile(r, ss, sa, A=A).T.copy()  # (C, n)
    own = np.flatnonzero(r == 0)
    exact[:, own] = (dipole_disc_reflectance(h / np.sqrt(np.pi), ss, sa, A=A) / (h * h))[:, None]
    table = exact - weights @ np.exp(-r[None, :] ** 2 / (2.0 * widths[:, None] ** 2))
    levels = np.maximum(1, np.floor(np.log2(widths / (1.2 * h)))).astype(np.int64)
    return SumPlan(np.asarray(widths, dtype=np.float64), levels, weights, offsets.astype(np.int64), table)


def dipole_seed_sum(
    shape: tuple[int, int, int],
    voxel_size: float,
    seed_index: NDArray[np.integer],
    flux: NDArray[np.floating],
    voxels: NDArray[np.integer],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
) -> NDArray[np.float64]:
    """M of (1), ``(C, len(voxels))``: every seed's flux times the dipole profile, summed at each voxel.

    Parameters
    ----------
    shape, voxel_size : the grid's shape and voxel size (mm).
    seed_index : ``(k,)`` linear indices of the seed voxels.
    flux : ``(k,)`` Φ_s, the flux entering at each seed (any unit: M is in that unit per mm²).
    voxels : ``(n,)`` linear indices of the voxels where M is wanted.
    sigma_s_prime, sigma_a : ``(C,)`` the medium's coefficients, mm⁻¹.
    A : float, default: 1.0
        The boundary's internal reflection parameter (:func:`sss_core.medium.optics.boundary_coefficient_a`).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.seed_sum import dipole_seed_sum
    >>> m = dipole_seed_sum((9, 9, 9), 0.5, np.array([364]), np.array([1.0]), np.array([364, 368]),
    ...                     np.array([2.19]), np.array([0.0021]))
    >>> m.shape, bool(m[0, 0] > m[0, 1] > 0)
    ((1, 2), True)
    """
    h = float(voxel_size)
    voxels = np.asarray(voxels, dtype=np.int64).reshape(-1)
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    flux = np.ascontiguousarray(flux, dtype=np.float64).reshape(-1)
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64).reshape(-1)
    out = np.zeros((len(sigma_s_prime), len(voxels)))
    if len(seed_index) == 0 or len(voxels) == 0:
        return out
    extent = h * float(np.sqrt(sum(n * n for n in shape)))
    plan = sum_plan(tuple(sigma_s_prime), tuple(np.asarray(sigma_a, dtype=np.float64).reshape(-1)), h, extent, A)
    position = np.full(shape, -1, dtype=np.int32)
    position.reshape(-1)[voxels] = np.arange(len(voxels), dtype=np.int32)
    seed_ijk = np.stack(np.unravel_index(seed_index, shape), axis=1).astype(np.int64)
    near_sum(seed_ijk, flux, position, plan.offsets, plan.table, out)
    # Each level's Gaussians go to that level's channels. Those of the coarser levels are carried down, level by
    # level, to the second finest and read at the voxels with the finest's: each step down widens a Gaussian by
    # one more tent, taken off its blur.
    finest = int(plan.levels.min())
    carried: NDArray[np.float64] | None = None
    voxel_ijk = np.stack(np.unravel_index(voxels, shape), axis=1).astype(np.float64)
    for level in range(int(plan.levels.max()), finest - 1, -1):
        step = 2**level
        nodes = tuple(int(n) // step + 3 for n in shape)
        channels = np.zeros((len(sigma_s_prime), *nodes))
        if carried is not None and level > finest:  # node n of this grid is at (n − 1)/2 + 1 of the coarser one's
            interpolate_add(carried, _nodes_on_coarser(nodes), channels.reshape(len(sigma_s_prime), -1))
        elif carried is not None:
            interpolate_add(carried, np.ascontiguousarray(voxel_ijk / (2 * step) + 1.0), out)
        chosen = np.flatnonzero(plan.levels == level)
        if len(chosen):
            flux_grid = np.zeros(nodes)
            splat(seed_ijk / step + 1.0, flux, flux_grid)
            first, second = np.empty(nodes), np.empty(nodes)
            widening = (step * h) ** 2 / 3.0 + sum((2**finer * h) ** 2 / 6.0 for finer in range(finest + 1, level))
            for i in chosen:
                width = float(plan.widths[i])
                blur = np.sqrt(width * width - widening)
                half = int(np.ceil(3.0 * blur / (step * h)))
                taps = np.exp(-(np.arange(-half, half + 1) * step * h) ** 2 / (2.0 * blur * blur)) * (width / blur)
                blur_axis(flux_grid, first, taps, 0)
                blur_axis(first, second, taps, 1)
                blur_axis(second, first, taps, 2)
                accumulate(first, np.ascontiguousarray(plan.weights[:, i]), channels)
        carried = channels
    assert carried is not None
    interpolate_add(carried, np.ascontiguousarray(voxel_ijk / 2**finest + 1.0), out)
    return out


@functools.lru_cache(maxsize=16)
def _nodes_on_coarser(nodes: tuple[int, ...]) -> NDArray[np.float64]:
    """``(n, 3)`` every node of a grid of these dimensions, in the node units of the grid twice as coarse."""
    points = np.ascontiguousarray(np.indices(nodes, dtype=np.float64).reshape(3, -1).T / 2.0 + 0.5)
    points.flags.writeable = False
    return points


# The numba kernels. ``near_sum`` adds the exact short-range table around every seed; ``splat``, ``blur_axis``
# and ``accumulate`` put the seeds' flux on a coarser grid, blur it with a Gaussian and add it to that grid's
# channels with their weights; ``interpolate_add`` reads a grid's channels trilinearly at given points: the next
# finer grid's nodes, or the voxels.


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
