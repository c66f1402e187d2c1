"""The finite-volume operator as a 7-point stencil on the occupied voxels, and the numba kernels that apply it.

Every row of the matrix of :mod:`plugins.voxel_diffusion.fvm` couples a cell
to at most its six face neighbours, so the matrix is stored as a stencil
rather than as a sparse matrix: per cell its six neighbours' numbers
(``neighbours``, -1 where there is none, in the order −x, +x, −y, +y, −z, +z),
and per cell and channel its diagonal and the conductances g of its three
upper faces (+x, +y, +z; a lower face's conductance is its neighbour's upper
one). The matrix-vector product is then one pass over the cells for all
channels at once, with no index arrays of a general sparse format to read,
and the multigrid of :mod:`plugins.voxel_diffusion.multigrid` builds its
coarse levels as stencils of the same form.

    (A φ)_i = d_i φ_i − Σ_faces g_f φ_neighbour(f)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class Stencil:
    """A symmetric 7-point operator on numbered cells of a grid, for C channels at once.

    Parameters
    ----------
    shape : tuple of int
        The grid's shape.
    coordinates : numpy.ndarray
        ``(n, 3)`` int64 grid coordinates of the cells (their numbers are the rows).
    neighbours : numpy.ndarray
        ``(n, 6)`` int32 number of the face neighbour (−x, +x, −y, +y, −z, +z), -1 where none.
    diagonal : numpy.ndarray
        ``(n, C)`` the diagonal d.
    upper : numpy.ndarray
        ``(n, 3, C)`` the conductance g ≥ 0 of the +x, +y, +z faces (0 where no neighbour).
    """

    shape: tuple[int, int, int]
    coordinates: NDArray[np.int64]
    neighbours: NDArray[np.int32]
    diagonal: NDArray[np.float64]
    upper: NDArray[np.float64]

    @property
    def n_cells(self) -> int:
        """Number of cells (rows)."""
        return int(self.diagonal.shape[0])

    @property
    def channels(self) -> int:
        """Number of channels."""
        return int(self.diagonal.shape[1])

    def apply(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A x`` for ``x`` ``(n, C)``.

        Examples
        --------
        >>> import numpy as np
        >>> from plugins.voxel_diffusion.stencil import stencil_of_grid
        >>> stencil = stencil_of_grid(np.ones((2, 1, 1), dtype=bool), np.ones((2, 1)), np.full((2, 1, 1), 0.5))
        >>> stencil.apply(np.array([[1.0], [2.0]]))  # d = 1 and g = 0.5 between the two cells
        array([[0. ],
               [1.5]])
        """
        out = np.empty_like(self.diagonal)
        apply_stencil(self.neighbours, self.diagonal, self.upper, np.ascontiguousarray(x, dtype=np.float64), out)
        return out

    @cached_property
    def matrices(self) -> tuple[sp.csr_matrix, ...]:
        """The same operator as one ``scipy.sparse`` matrix per channel (for pyamg and for checking)."""
        lower_cell = np.repeat(np.arange(self.n_cells), 3)
        upper_cell = self.neighbours[:, 1::2].reshape(-1)
        linked = upper_cell >= 0
        i, j = lower_cell[linked], upper_cell[linked]
        diagonal_index = np.arange(self.n_cells)
        rows = np.concatenate([i, j, diagonal_index])
        cols = np.concatenate([j, i, diagonal_index])
        result = []
        for channel in range(self.channels):
            g = self.upper[:, :, channel].reshape(-1)[linked]
            values = np.concatenate([-g, -g, self.diagonal[:, channel]])
            result.append(sp.csr_matrix((values, (rows, cols)), shape=(self.n_cells, self.n_cells)))
        return tuple(result)


@numba.njit(cache=True, nogil=True)
def dot(x: NDArray[np.floating], y: NDArray[np.floating]) -> float:  # pragma: no cover
    """x·y accumulated in float64, for float64 or float32 vectors.

    numba's, not numpy's: numpy's goes through the multithreaded BLAS, which
    on a loaded two-core machine was measured 30 times slower than one thread
    (6.7 ms against 0.23 ms for 177 000 numbers).
    """
    total = 0.0
    for k in range(x.shape[0]):
        total += x[k] * y[k]
    return total


@numba.njit(cache=True, nogil=True)
def number_cells(occupancy: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:  # pragma: no cover
    """The number of every occupied voxel (C order; -1 elsewhere) and the ``(n, 3)`` coordinates of each."""
    nx, ny, nz = occupancy.shape
    index = np.full((nx, ny, nz), -1, dtype=np.int64)
    coordinates = np.empty((occupancy.size, 3), dtype=np.int64)
    count = 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if occupancy[i, j, k]:
                    index[i, j, k] = count
                    coordinates[count, 0], coordinates[count, 1], coordinates[count, 2] = i, j, k
                    count += 1
    return index, coordinates[:count].copy()


@numba.njit(cache=True, nogil=True)
def neighbour_table(index: NDArray[np.int64], coordinates: NDArray[np.int64]) -> NDArray[np.int32]:  # pragma: no cover
    """``(n, 6)`` the numbers of each cell's face neighbours in ``index`` (-1 where empty or off the grid)."""
    n = coordinates.shape[0]
    shape = index.shape
    table = np.full((n, 6), -1, dtype=np.int32)
    for cell in range(n):
        for face in range(6):
            axis = face // 2
            step = 2 * (face % 2) - 1
            p = coordinates[cell, 0], coordinates[cell, 1], coordinates[cell, 2]
            q = p[axis] + step
            if q < 0 or q >= shape[axis]:
                continue
            if axis == 0:
                table[cell, face] = index[q, p[1], p[2]]
            elif axis == 1:
                table[cell, face] = index[p[0], q, p[2]]
            else:
                table[cell, face] = index[p[0], p[1], q]
    return table


@numba.njit(cache=True, nogil=True)
def apply_stencil(neighbours: NDArray[np.int32], diagonal: NDArray[np.float64], upper: NDArray[np.float64],
                  x: NDArray[np.float64], out: NDArray[np.float64]) -> None:  # pragma: no cover
    """``out = A x``, all channels in one pass over the cells."""
    n, channels = diagonal.shape
    for cell in range(n):
        for c in range(channels):
            out[cell, c] = diagonal[cell, c] * x[cell, c]
        for axis in range(3):
            below = neighbours[cell, 2 * axis]
            if below >= 0:
                for c in range(channels):
                    out[cell, c] -= upper[below, axis, c] * x[below, c]
            above = neighbours[cell, 2 * axis + 1]
            if above >= 0:
                for c in range(channels):
                    out[cell, c] -= upper[cell, axis, c] * x[above, c]


def stencil_of_grid(occupancy: NDArray[np.bool_], diagonal: NDArray[np.float64], upper: NDArray[np.float64]) -> Stencil:
    """A :class:`Stencil` on the occupied voxels of ``occupancy`` (C order) with the given coefficients.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.stencil import stencil_of_grid
    >>> stencil = stencil_of_grid(np.ones((2, 1, 1), dtype=bool), np.ones((2, 1)), np.full((2, 3, 1), 0.5))
    >>> stencil.matrices[0].toarray()  # the upper conductance of the last cell has no neighbour: unused
    array([[ 1. , -0.5],
           [-0.5,  1. ]])
    """
    grid = np.ascontiguousarray(occupancy, dtype=np.bool_)
    index, coordinates = number_cells(grid)
    neighbours = neighbour_table(index, coordinates)
    coefficients = np.zeros((len(coordinates), 3, diagonal.shape[1]))
    coefficients[:, : upper.shape[1]] = upper
    coefficients[neighbours[:, 1::2] < 0] = 0.0
    return Stencil(grid.shape, coordinates, neighbours, np.ascontiguousarray(diagonal, dtype=np.float64),
                   coefficients)
