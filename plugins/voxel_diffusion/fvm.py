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
positive), assembled once per channel with ``scipy.sparse``. The sources
and the reading of cell values at points are in
:mod:`plugins.voxel_diffusion.sources`, the linear solve in
:mod:`plugins.voxel_diffusion.solver`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.optics import boundary_coefficient_a


@dataclass(frozen=True, eq=False)
class VoxelSystem:
    """The assembled finite-volume system of one grid and material, per channel.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool, the cells.
    voxel_size : float
        h in mm.
    matrices : tuple of scipy.sparse.csr_matrix
        One ``(n, n)`` SPD matrix per channel, n the number of occupied voxels
        (in C order, ``np.flatnonzero(occupancy)``).
    open_cells : numpy.ndarray
        ``(b,)`` indices (into the n unknowns) of the cells with at least one open face.
    exit_conductance : numpy.ndarray
        ``(b, C)`` 1/(h/(2D) + 2A) of those cells: their exitance M = this × φ.
    open_area : numpy.ndarray
        ``(b,)`` their open face area in mm², after the staircase correction.
    """

    occupancy: NDArray[np.bool_]
    voxel_size: float
    matrices: tuple[sp.csr_matrix, ...]
    open_cells: NDArray[np.int64]
    exit_conductance: NDArray[np.float64]
    open_area: NDArray[np.float64]

    @property
    def n_cells(self) -> int:
        """Number of unknowns (occupied voxels)."""
        return int(self.matrices[0].shape[0])

    @property
    def channels(self) -> int:
        """Number of colour channels."""
        return len(self.matrices)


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


def _open_face_weights(padded: NDArray[np.bool_], cells: NDArray[np.int64], robin_axes: tuple[int, ...]) -> NDArray[np.float64]:
    """w = ‖n‖₂/‖n‖₁ of the smoothed occupancy's gradient at ``cells`` (padded-grid coordinates ``(b, 3)``)."""
    from scipy.ndimage import uniform_filter

    smooth = uniform_filter(padded.astype(np.float32), size=3, mode="constant")
    normal = np.zeros((len(cells), 3))
    for axis in range(3):
        if axis not in robin_axes:
            continue
        step = np.zeros(3, dtype=np.int64)
        step[axis] = 1
        upper = np.minimum(cells + step, np.asarray(padded.shape) - 1)
        lower = np.maximum(cells - step, 0)
        normal[:, axis] = smooth[tuple(lower.T)] - smooth[tuple(upper.T)]
    one = np.abs(normal).sum(axis=1)
    two = np.linalg.norm(normal, axis=1)
    # A cell whose open faces face opposite ways (a sheet one voxel thin) has no defined normal: full area.
    return np.where(one > 1e-6, two / np.maximum(one, 1e-300), 1.0)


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
    grid = check_occupancy(occupancy)
    h = float(voxel_size)
    if not np.isfinite(h) or h <= 0:
        raise SSSInputError(f"The voxel size must be a positive number of mm; got {voxel_size}.")
    n = int(np.count_nonzero(grid))
    scattering = per_cell(sigma_s_prime, n, "reduced scattering coefficient")
    absorption = per_cell(sigma_a, n, "absorption coefficient")
    channels = max(scattering.shape[1], absorption.shape[1])
    scattering = np.broadcast_to(scattering, (n, channels))
    absorption = np.broadcast_to(absorption, (n, channels))
    if not (np.all(np.isfinite(scattering)) and np.all(np.isfinite(absorption))) or np.any(scattering < 0) \
            or np.any(absorption < 0):
        raise SSSInputError("The scattering and absorption coefficients must be finite and non-negative in mm^-1.")
    extinction = scattering + absorption
    if np.any(extinction <= 0):
        raise SSSInputError("Voxel diffusion needs σs' + σa > 0 in every occupied voxel; the material has one with neither.")
    diffusion = 1.0 / (3.0 * extinction)
    coefficient_a = boundary_coefficient_a(eta)

    padded = np.pad(grid, 1)
    index = np.full(padded.shape, -1, dtype=np.int64)
    index[padded] = np.arange(n)
    first: list[NDArray[np.int64]] = []
    second: list[NDArray[np.int64]] = []
    open_count = np.zeros(n, dtype=np.int64)
    for axis in range(3):
        low = index[tuple(slice(0, -1) if a == axis else slice(None) for a in range(3))]
        high = index[tuple(slice(1, None) if a == axis else slice(None) for a in range(3))]
        both = (low >= 0) & (high >= 0)
        first.append(low[both])
        second.append(high[both])
        if axis in robin_axes:
            open_count += np.bincount(low[(low >= 0) & (high < 0)], minlength=n)
            open_count += np.bincount(high[(high >= 0) & (low < 0)], minlength=n)
    i, j = np.concatenate(first), np.concatenate(second)
    open_cells = np.flatnonzero(open_count)
    weights = np.ones(len(open_cells))
    if area_correction and len(open_cells):
        cell_coordinates = np.argwhere(padded)[open_cells]
        weights = _open_face_weights(padded, cell_coordinates, robin_axes)
    open_area = open_count[open_cells] * weights * h * h
    exit_conductance = 1.0 / (h / (2.0 * diffusion[open_cells]) + 2.0 * coefficient_a)

    matrices = []
    rows = np.concatenate([i, j, np.arange(n)])
    cols = np.concatenate([j, i, np.arange(n)])
    for channel in range(channels):
        d = diffusion[:, channel]
        conductance = h * 2.0 * d[i] * d[j] / (d[i] + d[j])
        diagonal = absorption[:, channel] * h**3
        diagonal += np.bincount(i, weights=conductance, minlength=n) + np.bincount(j, weights=conductance, minlength=n)
        diagonal[open_cells] += open_area * exit_conductance[:, channel]
        values = np.concatenate([-conductance, -conductance, diagonal])
        matrices.append(sp.csr_matrix((values, (rows, cols)), shape=(n, n)))
    return VoxelSystem(grid, h, tuple(matrices), open_cells.astype(np.int64), exit_conductance, open_area)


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
