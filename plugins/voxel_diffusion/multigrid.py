"""Geometric multigrid on the occupied voxels: 2×2×2 aggregation, Galerkin coarse stencils, red-black Gauss-Seidel.

The preconditioner of the voxel diffusion's conjugate gradients
(:mod:`plugins.voxel_diffusion.solver`). Every level is a 7-point
:class:`~plugins.voxel_diffusion.stencil.Stencil`, so the whole hierarchy is
built by one cheap numba pass per level and needs no algebraic set-up:

- **Aggregation.** The cells of a level are grouped by their grid
  coordinates halved (the eight voxels of a 2×2×2 block, those of them that
  are occupied); each group is one cell of the next level. The prolongation
  P is piecewise constant (a coarse value goes to each of its cells) and
  the restriction is Pᵀ (a coarse cell's residual is the sum of its cells').
- **Galerkin coarse operator.** A_c = Pᵀ A P is again a 7-point stencil: the
  conductance between two coarse cells is the sum of the fine conductances
  across the face between their blocks, and a coarse diagonal is the sum of
  its cells' diagonals minus twice the conductances inside the block (the
  absorption and Robin terms of the block add up, the inner couplings
  cancel). Only face neighbours at the fine level meet across a coarse
  face, so no other coupling appears. The coarsest level (at most
  ``COARSEST_CELLS`` cells) is solved exactly by its Cholesky factor.
- **Smoothing.** Red-black Gauss-Seidel (colour (x + y + z) mod 2: a cell's
  face neighbours have the other colour, so each colour is updated in
  parallel), red then black before the coarse correction and black then red
  after it. The V-cycle is then a symmetric positive-definite
  preconditioner for any SPD coarse operator, whatever ``over_correction``
  factor scales the coarse correction: the pre- and post-smoothers are each
  other's adjoints and S⁻ᵀ + S⁻¹ − A = D is positive.

- **Scaled coarse couplings.** Piecewise-constant aggregation corrects too
  little: for smooth error its Galerkin operator is twice as stiff as the
  operator rediscretised on the coarse grid (a 2×2×2 block's face sums four
  fine conductances h·D where the coarse cell's own would be 2h·D). So the
  couplings between blocks are scaled by ``scale`` (0.5 by default) while the
  leak of each block (its absorption and Robin terms) is summed as it is.
  This is Braess's over-correction applied where it belongs: the leak is
  right as it stands. Any such coarse operator is still SPD.
- **K-cycle.** On the coarse levels the correction can be two steps of
  flexible conjugate gradients preconditioned by the next level's cycle
  (``krylov``; Notay and Vassilevski), which makes the levels' weak
  corrections add up as a better one. The preconditioner is then no longer a
  fixed linear map, so the outer solver uses the flexible (Polak-Ribière) CG.

This module builds the hierarchy; :mod:`plugins.voxel_diffusion.cycle` runs
the cycle on it. See :mod:`plugins.voxel_diffusion.solver` for the measured
choices.

References
----------
- D. Braess, "Towards algebraic multigrid for elliptic problems of second
  order", Computing 55, 1995: aggregation with an over-correction factor.
- Y. Notay, P. S. Vassilevski, "Recursive Krylov-based multigrid cycles",
  Numerical Linear Algebra with Applications 15, 2008: the K-cycle.
- Y. Notay, "An aggregation-based algebraic multigrid method", ETNA 37, 2010.
- U. Trottenberg, C. Oosterlee, A. Schüller, "Multigrid", Academic Press,
  2001: red-black Gauss-Seidel and the symmetric V-cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from plugins.voxel_diffusion.stencil import Stencil, neighbour_table, number_cells

#: A level with at most this many cells is solved exactly (by its Cholesky factor, per channel).
COARSEST_CELLS = 400


@dataclass(frozen=True, eq=False)
class Level:
    """One level of the hierarchy in its own numbering: red cells first (``n_red`` of them), then black.

    ``neighbours`` ``(n, 6)`` int32 points at the cell itself where a face
    has no neighbour (its conductance is 0 there), so the loops have no
    branches; ``faces`` ``(C, n, 6)`` holds the six conductances of every
    cell and ``inverse_diagonal`` ``(C, n)`` 1/d, per channel (each
    channel's solve reads only its own contiguous part); ``parent`` ``(n,)``
    int32 is each cell's cell on the next level.
    """

    n_red: int
    neighbours: NDArray[np.int32]
    faces: NDArray[np.floating]
    inverse_diagonal: NDArray[np.floating]
    parent: NDArray[np.int32]


@dataclass(frozen=True, eq=False)
class Hierarchy:
    """The multigrid levels, finest first, and the fine operator in the finest level's numbering.

    ``order[k]`` is the cell (in the :class:`Stencil`'s numbering) that the
    finest level numbers k. ``faces`` ``(C, n, 6)`` and ``diagonal``
    ``(C, n)`` are the fine operator itself in float64 in that numbering
    (the conjugate gradients' matrix), ``levels`` the smoothing levels in
    ``dtype``, and ``coarsest_factor`` ``(C, m, m)`` the Cholesky factor L
    (A = L Lᵀ) of the coarsest operator, which is solved exactly.
    """

    order: NDArray[np.int64]
    neighbours: NDArray[np.int32]
    faces: NDArray[np.floating]
    diagonal: NDArray[np.floating]
    levels: tuple[Level, ...]
    coarsest_factor: NDArray[np.float64]

    @property
    def depth(self) -> int:
        """Number of levels, the coarsest (solved exactly) included."""
        return len(self.levels) + 1

    @property
    def channels(self) -> int:
        """Number of channels."""
        return int(self.diagonal.shape[0])


@numba.njit(cache=True, nogil=True)
def _galerkin(neighbours: NDArray[np.int32], diagonal: NDArray[np.float64], upper: NDArray[np.float64],
              parent: NDArray[np.int64], coarse_n: int, scale: float,
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # pragma: no cover
    """Pᵀ A P for piecewise-constant P, its conductances times ``scale``: the diagonal ``(m, C)``, upper ``(m, 3, C)``.

    Each fine cell brings its leak (diagonal minus its faces' conductances:
    absorption and Robin terms) to its block; a face between two blocks
    brings its conductance, times ``scale``, to both diagonals and to the
    coupling; a face inside a block cancels.
    """
    n, channels = diagonal.shape
    coarse_diagonal = np.zeros((coarse_n, channels))
    coarse_upper = np.zeros((coarse_n, 3, channels))
    for cell in range(n):
        p = parent[cell]
        for c in range(channels):
            coarse_diagonal[p, c] += diagonal[cell, c]
        for axis in range(3):
            below = neighbours[cell, 2 * axis]
            if below >= 0:
                for c in range(channels):
                    coarse_diagonal[p, c] -= upper[below, axis, c]
            above = neighbours[cell, 2 * axis + 1]
            if above < 0:
                continue
            q = parent[above]
            for c in range(channels):
                g = upper[cell, axis, c]
                coarse_diagonal[p, c] -= g
                if q != p:
                    coarse_upper[p, axis, c] += scale * g
                    coarse_diagonal[p, c] += scale * g
                    coarse_diagonal[q, c] += scale * g
    return coarse_diagonal, coarse_upper


def coarsen(stencil: Stencil, *, scale: float = 1.0) -> tuple[Stencil, NDArray[np.int64]]:
    """The coarse stencil of 2×2×2 aggregation (Galerkin when ``scale`` is 1) and each fine cell's coarse cell.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.multigrid import coarsen
    >>> from plugins.voxel_diffusion.stencil import stencil_of_grid
    >>> fine = stencil_of_grid(np.ones((4, 1, 1), dtype=bool), np.full((4, 1), 3.0), np.ones((4, 3, 1)))
    >>> coarse, parent = coarsen(fine)
    >>> parent.tolist(), coarse.matrices[0].toarray().tolist()  # 3 + 3 - 2, and the one face between blocks
    ([0, 0, 1, 1], [[4.0, -1.0], [-1.0, 4.0]])
    """
    shape = tuple((size + 1) // 2 for size in stencil.shape)
    halved = stencil.coordinates // 2
    occupied = np.zeros(shape, dtype=np.bool_)
    occupied[halved[:, 0], halved[:, 1], halved[:, 2]] = True
    index, coordinates = number_cells(occupied)
    parent = index[halved[:, 0], halved[:, 1], halved[:, 2]]
    diagonal, upper = _galerkin(stencil.neighbours, stencil.diagonal, stencil.upper, parent, len(coordinates), scale)
    coarse = Stencil((shape[0], shape[1], shape[2]), coordinates, neighbour_table(index, coordinates), diagonal, upper)
    return coarse, parent


@numba.njit(cache=True, nogil=True)
def _renumber(neighbours: NDArray[np.int32], upper: NDArray[np.float64], diagonal: NDArray[np.float64],
              order: NDArray[np.int64], rank: NDArray[np.int64], new_neighbours: NDArray[np.int32],
              faces: NDArray[np.floating], new_diagonal: NDArray[np.floating]) -> None:  # pragma: no cover
    """Fill the renumbered tables: cell k of the new numbering is ``order[k]``, ``rank`` the inverse."""
    n, channels = diagonal.shape
    for k in range(n):
        cell = order[k]
        for c in range(channels):
            new_diagonal[c, k] = diagonal[cell, c]
        for f in range(6):
            other = neighbours[cell, f]
            if other < 0:
                new_neighbours[k, f] = k
                for c in range(channels):
                    faces[c, k, f] = 0.0
                continue
            new_neighbours[k, f] = rank[other]
            owner = cell if f % 2 == 1 else other
            for c in range(channels):
                faces[c, k, f] = upper[owner, f // 2, c]


def _coloured(stencil: Stencil, order: NDArray[np.int64], rank: NDArray[np.int64], dtype: type,
              ) -> tuple[NDArray[np.int32], NDArray[np.floating], NDArray[np.floating]]:
    """``stencil`` renumbered by ``order``: self-pointing neighbours, all six conductances ``(C, n, 6)``, diagonal."""
    n, channels = stencil.n_cells, stencil.channels
    neighbours = np.empty((n, 6), dtype=np.int32)
    faces: NDArray[np.floating] = np.empty((channels, n, 6), dtype=dtype)
    diagonal: NDArray[np.floating] = np.empty((channels, n), dtype=dtype)
    _renumber(stencil.neighbours, stencil.upper, stencil.diagonal, order, rank, neighbours, faces, diagonal)
    return neighbours, faces, diagonal


@numba.njit(cache=True, nogil=True)
def _cholesky(matrix: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
    """The lower factor L of an SPD matrix, A = L Lᵀ (NaN where A is not positive definite)."""
    n = matrix.shape[0]
    factor = np.zeros((n, n))
    for j in range(n):
        total = matrix[j, j]
        for k in range(j):
            total -= factor[j, k] * factor[j, k]
        factor[j, j] = np.sqrt(total) if total > 0.0 else np.nan
        for i in range(j + 1, n):
            total = matrix[i, j]
            for k in range(j):
                total -= factor[i, k] * factor[j, k]
            factor[i, j] = total / factor[j, j]
    return factor


def build_hierarchy(stencil: Stencil, *, scale: float = 0.5, dtype: type = np.float32) -> Hierarchy:
    """Levels down to at most :data:`COARSEST_CELLS` cells (each level halves the grid, so this ends).

    ``scale`` multiplies the conductances of every coarse level (1: Galerkin;
    see :mod:`plugins.voxel_diffusion.solver` for the measured choice) and
    ``dtype`` is the precision the V-cycle runs in.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.multigrid import build_hierarchy
    >>> from plugins.voxel_diffusion.stencil import stencil_of_grid
    >>> stencil = stencil_of_grid(np.ones((16, 16, 16), dtype=bool), np.full((4096, 1), 7.0), np.ones((4096, 3, 1)))
    >>> [len(level.parent) for level in build_hierarchy(stencil).levels]  # then 64 cells, solved exactly
    [4096, 512]
    """
    stencils, parents = [stencil], []
    while stencils[-1].n_cells > COARSEST_CELLS:
        coarse, parent = coarsen(stencils[-1], scale=scale)
        stencils.append(coarse)
        parents.append(parent)
    orders, reds = [], []
    for level_stencil in stencils[:-1]:
        coordinates = level_stencil.coordinates
        black = ((coordinates[:, 0] + coordinates[:, 1] + coordinates[:, 2]) & 1).astype(bool)
        orders.append(np.concatenate([np.flatnonzero(~black), np.flatnonzero(black)]))
        reds.append(len(black) - int(np.count_nonzero(black)))
    orders.append(np.arange(stencils[-1].n_cells))
    ranks = []
    for order in orders:
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        ranks.append(rank)
    fine = _coloured(stencil, orders[0], ranks[0], np.float64)
    levels = []
    for k, parent in enumerate(parents):
        # The finest level is the operator's own tables in the cycle's precision (one renumbering, not two).
        neighbours, faces, diagonal = (fine[0], fine[1].astype(dtype), fine[2].astype(dtype)) if k == 0 \
            else _coloured(stencils[k], orders[k], ranks[k], dtype)
        levels.append(Level(reds[k], neighbours, faces, (1.0 / diagonal).astype(dtype),
                            ranks[k + 1][parent[orders[k]]].astype(np.int32)))
    # Our own Cholesky, not np.linalg: LAPACK's multithreaded inverse of this 217 × 217 matrix took 136 ms a
    # channel on the loaded two-core machine (under 1 ms with one thread), most of a new grid's set-up.
    factor = np.stack([_cholesky(matrix.toarray()) for matrix in stencils[-1].matrices])
    return Hierarchy(orders[0], *fine, tuple(levels), factor)
