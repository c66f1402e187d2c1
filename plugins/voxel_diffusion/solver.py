"""The linear solve of the voxel finite volumes: conjugate gradients with a multigrid or Jacobi preconditioner.

The CG loop is written out (:func:`_conjugate_gradients`) and its inner
products come from numba, and the multigrid preconditioner is one V-cycle
through the levels of a pyamg hierarchy (:func:`_v_cycle`), because the
inner products of scipy's and pyamg's solvers go through numpy's
multithreaded BLAS, which on a loaded two-core machine was measured 30 times
slower than one thread.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from plugins.voxel_diffusion.fvm import VoxelSystem, per_cell
from sss_core.errors import SSSInputError

LinearSolver = Literal["amg", "cg"]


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
    >>> from plugins.voxel_diffusion.fvm import assemble
    >>> from plugins.voxel_diffusion.solver import solve
    >>> system = assemble(np.ones((4, 4, 4), dtype=bool), np.full(64, 1.0), np.full(64, 0.1), voxel_size=0.5)
    >>> phi, _ = solve(system, np.ones((64, 1)), tolerance=1e-10)
    >>> bool(np.allclose(system.matrices[0] @ phi[:, 0], 1.0, atol=1e-8))
    True
    """
    if solver not in ("amg", "cg"):
        raise SSSInputError(f"Unknown linear solver '{solver}'; use 'amg' or 'cg'.")
    rhs_all = per_cell(source, system.n_cells, "source")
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
