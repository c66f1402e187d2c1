"""Finite volumes for steady diffusion on the occupied voxels of a grid, with the partial-current boundary.

Pure arrays in, arrays out: nothing here knows about scenes, shadow maps or
files, so the analytic tests drive it directly. See the package docstring of
:mod:`plugins.voxel_diffusion` for the equations and references.

Every occupied voxel i (centre x_i, edge h) is one cell with one unknown φ_i.
Integrating −∇·(D∇φ) + σa φ = q over the cell gives, in watts,

    Σ_interior faces g_ij (φ_i − φ_j) + Σ_open faces c_i φ_i + σa_i h³ φ_i = P_i

with

    g_ij = h · 2 D_i D_j / (D_i + D_j)          (harmonic mean of D across the face, D = 1/(3σt'))
    c_i  = w_i h² / (h/(2 D_i) + 2A)             (Robin face: half a cell of diffusion in series with 1/(2A))

where an *open* face is one between an occupied and an empty voxel. The
Robin face follows from the partial-current condition φ_b + 2AD ∂φ/∂n = 0
at the face (no incident flux there: the light enters as the volume source
P): the net outward flux density is j = φ_b/(2A) = D (φ_i − φ_b)/(h/2), so
j = φ_i / (h/(2D_i) + 2A), and j is also the radiant exitance M of the face.
w_i corrects the staircase's area: a plane of unit normal n is covered by
|n_x| + |n_y| + |n_z| times its area of voxel faces, so each open face of a
cell counts w_i = 1/‖n‖₁ of its area, with n estimated from the gradient of
the occupancy averaged over the 3×3×3 block around the cell (w_i = 1 on an
axis-aligned wall, 1/√3 on a 45° diagonal in all three axes).

The matrix is symmetric positive definite (every row's diagonal is the sum of
its off-diagonal conductances plus the Robin and absorption terms, which are
positive). It is assembled by numba kernels straight into the 7-point
stencil of :mod:`plugins.voxel_diffusion.stencil` (all channels in one
pass; 1.4 s with ``scipy.sparse`` at R = 128, see the package docstring). The sources
and the reading of cell values at points are in
:mod:`plugins.voxel_diffusion.sources`, the linear solve in
:mod:`plugins.voxel_diffusion.solver`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from plugins.voxel_diffusion.stencil import Stencil, neighbour_table, number_cells
from sss_core.plugins import SSSInputError, boundary_coefficient_a


@dataclass(frozen=True, eq=False)
class VoxelSystem:
    """The assembled finite-volume system of one grid and material, per channel.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool, the cells.
    voxel_size : float
        h in mm.
    stencil : Stencil
        The SPD operator of all channels as a 7-point stencil on the n occupied
        voxels (in C order, ``np.flatnonzero(occupancy)``).
    open_cells : numpy.ndarray
        ``(b,)`` indices (into the n unknowns) of the cells with at least one open face.
    exit_conductance : numpy.ndarray
        ``(b, C)`` 1/(h/(2D) + 2A) of those cells: their exitance M = this × φ.
    open_area : numpy.ndarray
        ``(b,)`` their open face area in mm², after the staircase correction.
    """

    occupancy: NDArray[np.bool_]
    voxel_size: float
    stencil: Stencil
    open_cells: NDArray[np.int64]
    exit_conductance: NDArray[np.float64]
    open_area: NDArray[np.float64]

    @property
    def matrices(self) -> tuple[sp.csr_matrix, ...]:
        """One ``(n, n)`` ``scipy.sparse`` matrix per channel, made on first use (for pyamg and for checking)."""
        return self.stencil.matrices

    @property
    def n_cells(self) -> int:
        """Number of unknowns (occupied voxels)."""
        return self.stencil.n_cells

    @property
    def channels(self) -> int:
        """Number of colour channels."""
        return self.stencil.channels


def per_cell(values: NDArray[np.floating], n: int, what: str) -> NDArray[np.float64]:
    """``values`` as ``(n, C)`` float64, refused in one sentence unless it has one row per occupied voxel."""
    array = np.asarray(values, dtype=np.float64)
    array = array[:, None] if array.ndim == 1 else array
    if array.ndim != 2 or array.shape[0] != n:
        raise SSSInputError(f"The {what} must be given per occupied voxel ({n} of them); got shape {array.shape}.")
    return array


def check_occupancy(occupancy: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``occupancy`` as a 3-D bool array with at least one occupied voxel; one sentence otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.fvm import check_occupancy
    >>> check_occupancy(np.ones((2, 2, 2), dtype=bool)).shape
    (2, 2, 2)
    """
    grid = np.asarray(occupancy)
    if grid.ndim != 3:
        raise SSSInputError(f"Voxel diffusion needs a 3-D occupancy grid; got an array of shape {grid.shape}.")
    grid = grid.astype(bool, copy=False)
    if not grid.any():
        raise SSSInputError(
            f"The voxel grid {grid.shape} has no occupied voxel, so there is nothing to diffuse light through; "
            "check that the mesh is closed, or raise the resolution."
        )
    return grid


@numba.njit(cache=True, nogil=True)
def _smoothed(occupancy: NDArray[np.bool_], i: int, j: int, k: int) -> float:  # pragma: no cover
    """The occupancy averaged over the 3×3×3 block around (i, j, k), 0 off the grid."""
    nx, ny, nz = occupancy.shape
    total = 0
    for a in range(max(i - 1, 0), min(i + 2, nx)):
        for b in range(max(j - 1, 0), min(j + 2, ny)):
            for c in range(max(k - 1, 0), min(k + 2, nz)):
                total += occupancy[a, b, c]
    return total / 27.0


@numba.njit(cache=True, nogil=True)
def _fill_coefficients(occupancy: NDArray[np.bool_], coordinates: NDArray[np.int64], neighbours: NDArray[np.int32],
                       diffusion: NDArray[np.float64], absorption: NDArray[np.float64], h: float,
                       coefficient_a: float, robin: NDArray[np.bool_], area_correction: bool,
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                  NDArray[np.float64]]:  # pragma: no cover
    """Per cell: the diagonal ``(n, C)``, the upper conductances ``(n, 3, C)``, the open area and 1/(h/(2D) + 2A).

    The open area of a cell is its open faces along the Robin axes times h²,
    times w = ‖n‖₂/‖n‖₁ of the smoothed occupancy's gradient when
    ``area_correction`` (1 where the gradient vanishes: a sheet one voxel
    thin, whose open faces face opposite ways, has no defined normal).
    """
    n, channels = diffusion.shape
    diagonal = np.empty((n, channels))
    upper = np.zeros((n, 3, channels))
    open_area = np.zeros(n)
    exit_conductance = np.empty((n, channels))
    for cell in range(n):
        for c in range(channels):
            diagonal[cell, c] = absorption[cell, c] * h**3
            exit_conductance[cell, c] = 1.0 / (h / (2.0 * diffusion[cell, c]) + 2.0 * coefficient_a)
        open_faces = 0
        for face in range(6):
            other = neighbours[cell, face]
            if other < 0:
                open_faces += robin[face // 2]
                continue
            for c in range(channels):
                di, dj = diffusion[cell, c], diffusion[other, c]
                g = h * 2.0 * di * dj / (di + dj)
                diagonal[cell, c] += g
                if face % 2 == 1:
                    upper[cell, face // 2, c] = g
        if open_faces == 0:
            continue
        weight = 1.0
        if area_correction:
            i, j, k = coordinates[cell, 0], coordinates[cell, 1], coordinates[cell, 2]
            gx = _smoothed(occupancy, i - 1, j, k) - _smoothed(occupancy, i + 1, j, k) if robin[0] else 0.0
            gy = _smoothed(occupancy, i, j - 1, k) - _smoothed(occupancy, i, j + 1, k) if robin[1] else 0.0
            gz = _smoothed(occupancy, i, j, k - 1) - _smoothed(occupancy, i, j, k + 1) if robin[2] else 0.0
            one = abs(gx) + abs(gy) + abs(gz)
            if one > 1e-6:
                weight = np.sqrt(gx * gx + gy * gy + gz * gz) / one
        open_area[cell] = open_faces * weight * h * h
        for c in range(channels):
            diagonal[cell, c] += open_area[cell] * exit_conductance[cell, c]
    return diagonal, upper, open_area, exit_conductance


def assemble(
    occupancy: NDArray[np.bool_],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    voxel_size: float,
    eta: float = 1.0,
    robin_axes: tuple[int, ...] = (0, 1, 2),
    area_correction: bool = True,
) -> VoxelSystem:
    """The finite-volume matrices of −∇·(D∇φ) + σa φ on the occupied voxels, with the Robin boundary.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool; faces at the array's edge count as open.
    sigma_s_prime, sigma_a : numpy.ndarray
        ``(n,)`` or ``(n, C)`` reduced scattering and absorption per occupied voxel (C order), mm⁻¹.
    voxel_size : float
        h, mm.
    eta : float, default: 1.0
        Relative index of refraction of the boundary (A = 1 when 1).
    robin_axes : tuple of int, default: (0, 1, 2)
        Axes whose open faces carry the partial-current condition; open faces
        along the others have zero flux (a mirror plane, for the slab tests).
    area_correction : bool, default: True
        Scale each open face by 1/‖n‖₁ (see the module doc) so that the
        staircase leaks through the area of the surface it stands for.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.fvm import assemble
    >>> system = assemble(np.ones((2, 1, 1), dtype=bool), np.full(2, 1.0), np.zeros(2), voxel_size=1.0,
    ...                   robin_axes=(0,))
    >>> system.matrices[0].toarray().round(4)  # g = h D = 1/3, c = 1/(h/(2D) + 2) = 2/7 on each end
    array([[ 0.619 , -0.3333],
           [-0.3333,  0.619 ]])
    """
    grid = np.ascontiguousarray(check_occupancy(occupancy))
    h = float(voxel_size)
    if not np.isfinite(h) or h <= 0:
        raise SSSInputError(f"The voxel size must be a positive number of mm; got {voxel_size}.")
    n = int(np.count_nonzero(grid))
    scattering = per_cell(sigma_s_prime, n, "reduced scattering coefficient")
    absorption = per_cell(sigma_a, n, "absorption coefficient")
    channels = max(scattering.shape[1], absorption.shape[1])
    scattering = np.broadcast_to(scattering, (n, channels))
    absorption = np.broadcast_to(absorption, (n, channels))
    # min and max, not np.all(np.isfinite(...)): no temporaries of (n, C); a NaN makes the minimum NaN, which
    # fails the comparison.
    if not (scattering.min() >= 0 and absorption.min() >= 0 and np.isfinite(scattering.max())
            and np.isfinite(absorption.max())):
        raise SSSInputError("The scattering and absorption coefficients must be finite and non-negative in mm^-1.")
    extinction = scattering + absorption
    if not extinction.min() > 0:
        raise SSSInputError("Voxel diffusion needs σs' + σa > 0 in every occupied voxel; the material has one with neither.")
    diffusion = np.ascontiguousarray(1.0 / (3.0 * extinction))
    robin = np.zeros(3, dtype=np.bool_)
    robin[[axis for axis in robin_axes if axis in (0, 1, 2)]] = True
    index, coordinates = number_cells(grid)
    neighbours = neighbour_table(index, coordinates)
    diagonal, upper, open_area, exit_conductance = _fill_coefficients(
        grid, coordinates, neighbours, diffusion, np.ascontiguousarray(absorption), h,
        boundary_coefficient_a(eta), robin, bool(area_correction))
    open_cells = np.flatnonzero(open_area > 0)
    stencil = Stencil(grid.shape, coordinates, neighbours, diagonal, upper)
    return VoxelSystem(grid, h, stencil, open_cells.astype(np.int64), exit_conductance[open_cells],
                       open_area[open_cells])


def exitance(system: VoxelSystem, phi: NDArray[np.floating]) -> NDArray[np.float64]:
    """Radiant exitance M = φ/(h/(2D) + 2A) of the open cells, ``(b, C)`` in W mm⁻² (see the module doc).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.fvm import assemble, exitance
    >>> system = assemble(np.ones((1, 1, 1), dtype=bool), np.full(1, 1.0), np.zeros(1), voxel_size=1.0)
    >>> exitance(system, np.array([[7.0]]))  # 7 / (1/(2/3) + 2)
    array([[2.]])
    """
    values = np.asarray(phi, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    return np.asarray(values[system.open_cells] * system.exit_conductance, dtype=np.float64)
