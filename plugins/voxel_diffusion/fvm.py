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
positive), assembled once per channel with ``scipy.sparse``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.optics import boundary_coefficient_a

LinearSolver = Literal["amg", "cg"]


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


def _per_cell(values: NDArray[np.floating], n: int, what: str) -> NDArray[np.float64]:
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
    scattering = _per_cell(sigma_s_prime, n, "reduced scattering coefficient")
    absorption = _per_cell(sigma_a, n, "absorption coefficient")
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
    >>> from plugins.voxel_diffusion.fvm import cell_index, trilinear_weights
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
    >>> from plugins.voxel_diffusion.fvm import deposit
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
    if len(points) == 0:
        return np.zeros((int(numbers.max()) + 1, power.shape[1]))
    weights = trilinear_weights(numbers, origin=origin, voxel_size=voxel_size, points=points, nearest=nearest)
    return np.asarray(weights.T @ power, dtype=np.float64)


@numba.njit(cache=True, nogil=True)
def _dot(x: NDArray[np.float64], y: NDArray[np.float64]) -> float:  # pragma: no cover
    total = 0.0
    for k in range(x.shape[0]):
        total += x[k] * y[k]
    return total


def _v_cycle(hierarchy: Any, level: int, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """One symmetric V-cycle of a pyamg hierarchy from a zero guess, from its levels' own operators and smoothers."""
    levels = hierarchy.levels
    matrix = levels[level].A
    if level == len(levels) - 1:
        return np.asarray(hierarchy.coarse_solver(matrix, rhs), dtype=np.float64).reshape(-1)
    x = np.zeros_like(rhs)
    levels[level].presmoother(matrix, x, rhs)
    coarse = _v_cycle(hierarchy, level + 1, np.asarray(levels[level].R @ (rhs - matrix @ x)))
    x += levels[level].P @ coarse
    levels[level].postsmoother(matrix, x, rhs)
    return x


def _conjugate_gradients(
    matrix: sp.csr_matrix,
    rhs: NDArray[np.float64],
    precondition: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    start: NDArray[np.float64] | None,
    tolerance: float,
    limit: int,
) -> tuple[NDArray[np.float64], int]:
    """Preconditioned CG to ‖r‖ ≤ tolerance ‖b‖, with numba inner products.

    Written out rather than taken from scipy or pyamg because their inner
    products go through a multithreaded BLAS, which on a loaded two-core
    machine was measured 30 times slower than one thread (6.7 ms against
    0.23 ms for a dot of 177 000 numbers): most of a solve's time.
    """
    x = np.zeros_like(rhs) if start is None else start.copy()
    residual = rhs - matrix @ x if start is not None else rhs.copy()
    goal = tolerance * np.sqrt(_dot(rhs, rhs))
    if np.sqrt(_dot(residual, residual)) <= goal:
        return x, 0
    z = precondition(residual)
    direction = z.copy()
    rz = _dot(residual, z)
    for iteration in range(1, limit + 1):
        product = matrix @ direction
        step = rz / _dot(direction, product)
        x += step * direction
        residual -= step * product
        if np.sqrt(_dot(residual, residual)) <= goal:
            return x, iteration
        z = precondition(residual)
        rz_next = _dot(residual, z)
        direction = z + (rz_next / rz) * direction
        rz = rz_next
    return x, limit


def solve(
    system: VoxelSystem,
    source: NDArray[np.floating],
    *,
    solver: LinearSolver = "amg",
    tolerance: float = 1e-4,
    hierarchies: list[Any] | None = None,
    initial: NDArray[np.floating] | None = None,
) -> tuple[NDArray[np.float64], list[int]]:
    """φ per occupied voxel and channel, ``(n, C)``, and the iterations each channel took.

    Parameters
    ----------
    system : VoxelSystem
    source : numpy.ndarray
        ``(n, C)`` power P per occupied voxel, W.
    solver : {"amg", "cg"}, default: "amg"
        "amg": conjugate gradients preconditioned by one V-cycle of pyamg's
        classical (Ruge-Stüben) multigrid, Gauss-Seidel forward before and
        backward after (a symmetric preconditioner); "cg": conjugate gradients with a
        Jacobi preconditioner (no set-up, more iterations).
    tolerance : float, default: 1e-4
        Relative residual ‖Aφ − P‖ / ‖P‖ per channel.
    hierarchies : list, optional
        The multigrid hierarchy per channel, made here once and kept in this
        list by the caller so that a later solve with the same matrices (only
        the light moved) skips the set-up.
    initial : numpy.ndarray, optional
        ``(n, C)`` a starting guess (the previous frame's φ).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.voxel_diffusion.fvm import assemble, solve
    >>> system = assemble(np.ones((4, 4, 4), dtype=bool), np.full(64, 1.0), np.full(64, 0.1), voxel_size=0.5)
    >>> phi, _ = solve(system, np.ones((64, 1)), tolerance=1e-10)
    >>> bool(np.allclose(system.matrices[0] @ phi[:, 0], 1.0, atol=1e-8))
    True
    """
    if solver not in ("amg", "cg"):
        raise SSSInputError(f"Unknown linear solver '{solver}'; use 'amg' or 'cg'.")
    rhs_all = _per_cell(source, system.n_cells, "source")
    rhs_all = np.broadcast_to(rhs_all, (system.n_cells, system.channels))
    phi = np.zeros((system.n_cells, system.channels))
    iterations: list[int] = []
    for channel, matrix in enumerate(system.matrices):
        rhs = np.ascontiguousarray(rhs_all[:, channel])
        norm = float(np.sqrt(_dot(rhs, rhs)))
        if norm == 0.0:
            iterations.append(0)
            continue
        start = None if initial is None else np.ascontiguousarray(np.asarray(initial, dtype=np.float64)[:, channel])
        precondition: Callable[[NDArray[np.float64]], NDArray[np.float64]]
        if solver == "cg":
            inverse_diagonal = 1.0 / matrix.diagonal()

            def precondition(v: NDArray[np.float64], d: NDArray[np.float64] = inverse_diagonal) -> NDArray[np.float64]:
                return d * v

            limit = 20 * system.n_cells
        else:
            import pyamg

            if hierarchies is not None and len(hierarchies) > channel:
                hierarchy = hierarchies[channel]
            else:
                # Classical (Ruge-Stüben) AMG suits this M-matrix: on the R = 96 bunny it set up as fast as
                # smoothed aggregation and its CG solve took half the time (4 iterations to 1e-4 either way).
                hierarchy = pyamg.ruge_stuben_solver(
                    matrix,
                    presmoother=("gauss_seidel", {"sweep": "forward"}),
                    postsmoother=("gauss_seidel", {"sweep": "backward"}),
                )
                if hierarchies is not None:
                    hierarchies.append(hierarchy)

            def precondition(v: NDArray[np.float64], h: Any = hierarchy) -> NDArray[np.float64]:
                return _v_cycle(h, 0, v)

            limit = 500
        phi[:, channel], count = _conjugate_gradients(matrix, rhs, precondition, start, tolerance, limit)
        iterations.append(count)
        residual = rhs - matrix @ phi[:, channel]
        achieved = float(np.sqrt(_dot(residual, residual))) / norm
        if not achieved <= 10.0 * tolerance:
            raise SSSInputError(
                f"The voxel diffusion solve reached a relative residual of {achieved:.1e} only (asked for "
                f"{tolerance:.0e}); loosen the tolerance option or try the other solver."
            )
    return phi, iterations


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
