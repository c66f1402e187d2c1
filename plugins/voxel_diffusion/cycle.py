"""The multigrid cycle on a :class:`~plugins.voxel_diffusion.multigrid.Hierarchy`: smoothing, transfers, K-cycle.

Red-black Gauss-Seidel, the restriction Pᵀ and prolongation P of 2×2×2
aggregation, the exact solve of the coarsest level, and the V- or K-cycle
that puts them together. The method and its references are in
:mod:`plugins.voxel_diffusion.multigrid`; every inner product and product
here is a numba loop, never numpy's multithreaded BLAS.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from plugins.voxel_diffusion.multigrid import Hierarchy
from plugins.voxel_diffusion.stencil import dot


@numba.njit(cache=True, nogil=True, fastmath=True)
def _relax(neighbours: NDArray[np.int32], faces: NDArray[np.floating], inverse_diagonal: NDArray[np.floating],
           rhs: NDArray[np.floating], x: NDArray[np.floating], first: int, last: int) -> None:  # pragma: no cover
    """Gauss-Seidel on cells ``first`` to ``last`` − 1 (of one colour, so no two are neighbours), one channel."""
    for cell in range(first, last):
        total = rhs[cell]
        for f in range(6):
            total += faces[cell, f] * x[neighbours[cell, f]]
        x[cell] = total * inverse_diagonal[cell]


@numba.njit(cache=True, nogil=True, fastmath=True)
def _restrict_residual(neighbours: NDArray[np.int32], faces: NDArray[np.floating],
                       inverse_diagonal: NDArray[np.floating], rhs: NDArray[np.floating], x: NDArray[np.floating],
                       parent: NDArray[np.int32], last: int, coarse: NDArray[np.floating]) -> None:  # pragma: no cover
    """coarse = Pᵀ (rhs − A x), from the cells before ``last`` only (the others' residual is 0 after their sweep)."""
    coarse[:] = 0.0
    for cell in range(last):
        residual = rhs[cell] - x[cell] / inverse_diagonal[cell]
        for f in range(6):
            residual += faces[cell, f] * x[neighbours[cell, f]]
        coarse[parent[cell]] += residual


@numba.njit(cache=True, nogil=True)
def _prolong(x: NDArray[np.floating], coarse: NDArray[np.floating], parent: NDArray[np.int32]) -> None:  # pragma: no cover
    """x += P coarse."""
    for cell in range(x.shape[0]):
        x[cell] += coarse[parent[cell]]


@numba.njit(cache=True, nogil=True)
def _dense_solve(factor: NDArray[np.float64], rhs: NDArray[np.floating]) -> NDArray[np.floating]:  # pragma: no cover
    """A⁻¹ rhs from A's Cholesky factor, in float64, returned in rhs's precision."""
    n = factor.shape[0]
    y = np.empty(n)
    for i in range(n):
        total = float(rhs[i])
        for k in range(i):
            total -= factor[i, k] * y[k]
        y[i] = total / factor[i, i]
    for i in range(n - 1, -1, -1):
        total = y[i]
        for k in range(i + 1, n):
            total -= factor[k, i] * y[k]
        y[i] = total / factor[i, i]
    out = np.empty_like(rhs)
    for i in range(n):
        out[i] = y[i]
    return out


@numba.njit(cache=True, nogil=True, fastmath=True)
def _apply_level(neighbours: NDArray[np.int32], faces: NDArray[np.floating], inverse_diagonal: NDArray[np.floating],
                 x: NDArray[np.floating], out: NDArray[np.floating]) -> None:  # pragma: no cover
    """out = A x on a level (one channel)."""
    for cell in range(x.shape[0]):
        value = x[cell] / inverse_diagonal[cell]
        for f in range(6):
            value -= faces[cell, f] * x[neighbours[cell, f]]
        out[cell] = value


def _coarse_solve(hierarchy: Hierarchy, rhs: NDArray[np.floating], channel: int, level: int, sweeps: int,
                  coarse_sweeps: int, krylov: bool) -> NDArray[np.floating]:
    """An approximation of A⁻¹ rhs on ``level`` ≥ 1: exact on the coarsest, else one cycle or two K-cycle steps.

    The two steps of flexible CG from zero, in the closed form of Notay and
    Vassilevski (the second is skipped when the first has cut the residual
    to a quarter, or when a curvature is not positive, which rounding in
    float32 can cause on a nearly singular level).
    """
    def cycle(r: NDArray[np.floating]) -> NDArray[np.floating]:
        return v_cycle(hierarchy, r, channel, sweeps=sweeps, coarse_sweeps=coarse_sweeps, level=level,
                       krylov=krylov)

    if level == len(hierarchy.levels) or not krylov:
        return cycle(rhs)
    current = hierarchy.levels[level]
    operator = current.neighbours, current.faces[channel], current.inverse_diagonal[channel]
    c1 = cycle(rhs)
    v1 = np.empty_like(c1)
    _apply_level(*operator, c1, v1)
    rho1, alpha1 = dot(c1, v1), dot(c1, rhs)
    if rho1 <= 0.0:
        return c1
    residual = rhs - (alpha1 / rho1) * v1
    if dot(residual, residual) <= 0.0625 * dot(rhs, rhs):
        return (alpha1 / rho1) * c1
    c2 = cycle(residual)
    v2 = np.empty_like(c2)
    _apply_level(*operator, c2, v2)
    gamma, beta, alpha2 = dot(c2, v1), dot(c2, v2), dot(c2, residual)
    rho2 = beta - gamma * gamma / rho1
    if rho2 <= 0.0:
        return (alpha1 / rho1) * c1
    return (alpha1 / rho1 - gamma * alpha2 / (rho1 * rho2)) * c1 + (alpha2 / rho2) * c2


def v_cycle(hierarchy: Hierarchy, rhs: NDArray[np.floating], channel: int, *, sweeps: int = 1,
            coarse_sweeps: int = 1, level: int = 0, krylov: bool = False) -> NDArray[np.floating]:
    """One cycle from a zero guess: an approximation of A⁻¹ rhs for one channel, in ``level``'s numbering.

    Red then black ``sweeps`` times (``coarse_sweeps`` below the finest
    level), the coarse correction, then black and red as many times. The
    first red sweep from zero is rhs/d; after the last black sweep only the
    red cells have a residual, so only they are restricted. With ``krylov``
    false this is the symmetric V-cycle (a fixed SPD preconditioner); with it
    the coarse corrections are K-cycle steps (:func:`_coarse_solve`).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.cycle import v_cycle
    >>> from plugins.voxel_diffusion.multigrid import build_hierarchy
    >>> from plugins.voxel_diffusion.stencil import stencil_of_grid
    >>> stencil = stencil_of_grid(np.ones((16, 16, 16), dtype=bool), np.full((4096, 1), 6.5), np.ones((4096, 3, 1)))
    >>> hierarchy = build_hierarchy(stencil)
    >>> rhs = np.ones(4096)
    >>> x = np.empty(4096)
    >>> x[hierarchy.order] = v_cycle(hierarchy, rhs.astype(np.float32), 0)
    >>> bool(np.linalg.norm(rhs - stencil.apply(x[:, None])[:, 0]) < 0.5 * np.linalg.norm(rhs))
    True
    """
    if level == len(hierarchy.levels):
        return _dense_solve(hierarchy.coarsest_factor[channel], rhs)
    current = hierarchy.levels[level]
    arrays = current.neighbours, current.faces[channel], current.inverse_diagonal[channel]
    n_red, n = current.n_red, len(current.parent)
    count = sweeps if level == 0 else coarse_sweeps
    x = np.empty_like(rhs)
    x[n_red:] = 0.0
    x[:n_red] = rhs[:n_red] * arrays[2][:n_red]
    _relax(*arrays, rhs, x, n_red, n)
    for _ in range(count - 1):
        _relax(*arrays, rhs, x, 0, n_red)
        _relax(*arrays, rhs, x, n_red, n)
    coarse_n = len(hierarchy.levels[level + 1].parent) if level + 1 < len(hierarchy.levels) \
        else hierarchy.coarsest_factor.shape[1]
    coarse_rhs = np.empty(coarse_n, dtype=rhs.dtype)
    _restrict_residual(*arrays, rhs, x, current.parent, n_red, coarse_rhs)
    correction = _coarse_solve(hierarchy, coarse_rhs, channel, level + 1, sweeps, coarse_sweeps, krylov)
    _prolong(x, correction, current.parent)
    for _ in range(count):
        _relax(*arrays, rhs, x, n_red, n)
        _relax(*arrays, rhs, x, 0, n_red)
    return x
