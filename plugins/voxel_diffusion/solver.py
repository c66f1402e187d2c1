"""The linear solve of the voxel finite volumes: conjugate gradients with a multigrid or Jacobi preconditioner.

``solver="multigrid"`` (the default) runs flexible conjugate gradients on
the finite-volume stencil itself in float64, preconditioned by one cycle of
the voxels' own geometric multigrid (:mod:`plugins.voxel_diffusion.multigrid`)
in float32, every loop a numba kernel, one channel per task on the
project's worker threads (:mod:`sss_core.solver.threads`). The hierarchy is built
in one pass per level with no algebraic set-up, so a new grid (a deforming
object's next frame) costs little more than a relit one.

Choices, measured at R = 128 (bunny, marble, 419 435 voxels, tolerance
1e-3, five relit frames, medians, the shared two-core machine with another
process on one core; each pair in one sitting):

- coarse couplings scaled by 0.5 rather than Galerkin's 1: 9 CG iterations
  from zero on a surface source instead of 16 (0.4: 9, 0.6: 9–12 relit);
- two red-black sweeps (``SWEEPS``) rather than one: 6–9 iterations over the
  three channels of a relit frame instead of 12, solve 110 against 135–141
  ms; more sweeps on the coarse levels only: 137–144 ms; over-relaxation
  (SOR ω = 1.3) 12–17 iterations and slower;
- the K-cycle (``KRYLOV``) rather than the V-cycle: 2 iterations per channel
  instead of 2–3, solve 133–139 against 155–166 ms in the same sitting;
- float32 in the cycle: no slower than float64 and half the memory; the
  outer CG stays float64, so φ is that of the float64 matrix.

``"amg"`` (pyamg's classical Ruge-Stüben multigrid as the preconditioner)
and ``"cg"`` (Jacobi) are the earlier solvers, kept for checking: all three
solve the same matrix to the same tolerance. Their CG loop is written out
(:func:`_conjugate_gradients`) with numba inner products, because the inner
products of scipy's and pyamg's solvers go through numpy's multithreaded
BLAS, which on a loaded two-core machine was measured 30 times slower than
one thread.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from plugins.voxel_diffusion.cycle import v_cycle
from plugins.voxel_diffusion.fvm import VoxelSystem, per_cell
from plugins.voxel_diffusion.multigrid import Hierarchy, build_hierarchy
from plugins.voxel_diffusion.stencil import dot
from sss_core.plugins import SSSInputError, default_workers, worker_pool

LinearSolver = Literal["multigrid", "amg", "cg"]
LINEAR_SOLVERS: tuple[str, ...] = ("multigrid", "amg", "cg")

#: Red-black Gauss-Seidel sweeps before and after each coarse correction, on every level (see the module doc).
SWEEPS = 2
#: Coarse corrections by two flexible-CG steps (the K-cycle) rather than one V-cycle (see the module doc).
KRYLOV = True


@numba.njit(cache=True, nogil=True)
def _apply_dot(neighbours: NDArray[np.int32], faces: NDArray[np.float64], diagonal: NDArray[np.float64],
               p: NDArray[np.float64], q: NDArray[np.float64]) -> float:  # pragma: no cover
    """q = A p for one channel of the stencil (self-pointing neighbours, six faces), and p·q."""
    total = 0.0
    for cell in range(p.shape[0]):
        value = diagonal[cell] * p[cell]
        for f in range(6):
            value -= faces[cell, f] * p[neighbours[cell, f]]
        q[cell] = value
        total += value * p[cell]
    return total


@numba.njit(cache=True, nogil=True)
def _step(x: NDArray[np.float64], residual: NDArray[np.float64], p: NDArray[np.float64], q: NDArray[np.float64],
          alpha: float) -> float:  # pragma: no cover
    """x += αp, r −= αq; returns r·r."""
    total = 0.0
    for k in range(x.shape[0]):
        x[k] += alpha * p[k]
        residual[k] -= alpha * q[k]
        total += residual[k] * residual[k]
    return total


@numba.njit(cache=True, nogil=True)
def _direction(p: NDArray[np.float64], z: NDArray[np.float32], beta: float) -> None:  # pragma: no cover
    """p = z + βp."""
    for k in range(p.shape[0]):
        p[k] = z[k] + beta * p[k]


@numba.njit(cache=True, nogil=True)
def _reorder(values: NDArray[np.float64], order: NDArray[np.int64], to_channels: bool,
             ) -> NDArray[np.float64]:  # pragma: no cover
    """``(n, C)`` in the stencil's numbering to ``(C, n)`` in the hierarchy's (row k is cell ``order[k]``), or back."""
    n = order.shape[0]
    channels = values.shape[1] if to_channels else values.shape[0]
    out = np.empty((channels, n)) if to_channels else np.empty((n, channels))
    for c in range(channels):
        for k in range(n):
            if to_channels:
                out[c, k] = values[order[k], c]
            else:
                out[order[k], c] = values[c, k]
    return out


def _multigrid_channel(hierarchy: Hierarchy, channel: int, rhs: NDArray[np.float64], x: NDArray[np.float64],
                       tolerance: float, limit: int) -> tuple[int, float]:
    """CG on one channel in the hierarchy's numbering, from and into ``x``: the iterations and the residual reached."""
    operator = hierarchy.neighbours, hierarchy.faces[channel], hierarchy.diagonal[channel]
    dtype = hierarchy.levels[0].faces.dtype if hierarchy.levels else np.float64
    norm = float(np.sqrt(dot(rhs, rhs)))
    product = np.empty_like(rhs)
    _apply_dot(*operator, x, product)
    residual = rhs - product
    goal = tolerance * norm
    squared = dot(residual, residual)
    iteration = 0
    if np.sqrt(squared) > goal:
        z = v_cycle(hierarchy, residual.astype(dtype), channel, sweeps=SWEEPS, coarse_sweeps=SWEEPS, krylov=KRYLOV)
        direction = z.astype(np.float64)
        rz = dot(residual, z)
        for iteration in range(1, limit + 1):  # noqa: B007 - the count is returned
            step = rz / _apply_dot(*operator, direction, product)
            squared = _step(x, residual, direction, product, step)
            if np.sqrt(squared) <= goal:
                break
            previous = z
            z = v_cycle(hierarchy, residual.astype(dtype), channel, sweeps=SWEEPS, coarse_sweeps=SWEEPS, krylov=KRYLOV)
            rz_next = dot(residual, z)
            # Polak-Ribiere: the flexible form, for a preconditioner that is not quite a fixed linear map.
            beta = (rz_next - dot(residual, previous)) / rz if KRYLOV else rz_next / rz
            _direction(direction, z, beta)
            rz = rz_next
    # The residual of CG's own recurrence, r − αAp in float64 from the true r of the start: within rounding of
    # rhs − Ax after these few iterations, and a product of A the less (3.5 ms a channel at R = 128).
    return iteration, float(np.sqrt(squared)) / norm


def _solve_multigrid(hierarchy: Hierarchy, rhs: NDArray[np.float64], initial: NDArray[np.floating] | None,
                     tolerance: float) -> tuple[NDArray[np.float64], list[int], list[float]]:
    """All channels, each a task on the solver's worker threads (the kernels release the GIL)."""
    order = hierarchy.order
    local_rhs = _reorder(rhs, order, True)
    channels = rhs.shape[1]
    local_x = (np.zeros((channels, len(order))) if initial is None
               else _reorder(np.ascontiguousarray(initial, dtype=np.float64), order, True))

    def one(channel: int) -> tuple[int, float]:
        if not local_rhs[channel].any():
            local_x[channel] = 0.0
            return 0, 0.0
        return _multigrid_channel(hierarchy, channel, local_rhs[channel], local_x[channel], tolerance, 200)

    workers = min(default_workers(), channels)
    results = list(worker_pool(workers).map(one, range(channels))) if workers > 1 else [one(c) for c in range(channels)]
    return _reorder(local_x, order, False), [count for count, _ in results], [achieved for _, achieved in results]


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
    goal = tolerance * np.sqrt(dot(rhs, rhs))
    if np.sqrt(dot(residual, residual)) <= goal:
        return x, 0
    z = precondition(residual)
    direction = z.copy()
    rz = dot(residual, z)
    for iteration in range(1, limit + 1):
        product = matrix @ direction
        step = rz / dot(direction, product)
        x += step * direction
        residual -= step * product
        if np.sqrt(dot(residual, residual)) <= goal:
            return x, iteration
        z = precondition(residual)
        rz_next = dot(residual, z)
        direction = z + (rz_next / rz) * direction
        rz = rz_next
    return x, limit


def solve(
    system: VoxelSystem,
    source: NDArray[np.floating],
    *,
    solver: LinearSolver = "multigrid",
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
    solver : {"multigrid", "amg", "cg"}, default: "multigrid"
        "multigrid": flexible conjugate gradients preconditioned by one
        K-cycle of the voxels' geometric multigrid
        (:mod:`plugins.voxel_diffusion.multigrid`), one channel per worker
        thread; "amg": conjugate gradients
        preconditioned by one V-cycle of pyamg's classical (Ruge-Stüben)
        multigrid, Gauss-Seidel forward before and backward after; "cg":
        conjugate gradients with a Jacobi preconditioner (no set-up, many
        iterations). All three solve the same matrix, so they reach the
        same φ to the tolerance.
    tolerance : float, default: 1e-4
        Relative residual ‖Aφ − P‖ / ‖P‖ per channel.
    hierarchies : list, optional
        The multigrid hierarchy ("multigrid": one for all channels; "amg":
        one per channel), made here once and kept in this list by the caller
        so that a later solve with the same matrices (only the light moved)
        skips the set-up.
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
    if solver not in LINEAR_SOLVERS:
        raise SSSInputError(f"Unknown linear solver {solver!r}; use one of {', '.join(LINEAR_SOLVERS)}.")
    rhs_all = per_cell(source, system.n_cells, "source")
    if rhs_all.shape[1] not in (1, system.channels):
        raise SSSInputError(f"The source must have 1 or {system.channels} channels; got {rhs_all.shape[1]}.")
    rhs_all = np.broadcast_to(rhs_all, (system.n_cells, system.channels))
    if initial is not None and np.shape(initial) != (system.n_cells, system.channels):
        raise SSSInputError(f"The starting guess must have shape {(system.n_cells, system.channels)}; "
                            f"got {np.shape(initial)}.")
    if solver == "multigrid":
        if hierarchies:
            hierarchy = hierarchies[0]
        else:
            hierarchy = build_hierarchy(system.stencil)
            if hierarchies is not None:
                hierarchies.append(hierarchy)
        phi, counts, reached = _solve_multigrid(hierarchy, np.ascontiguousarray(rhs_all, dtype=np.float64), initial,
                                                tolerance)
        for achieved in reached:
            _check_residual(achieved, tolerance)
        return phi, counts
    phi = np.zeros((system.n_cells, system.channels))
    iterations: list[int] = []
    for channel, matrix in enumerate(system.matrices):
        rhs = np.ascontiguousarray(rhs_all[:, channel])
        norm = float(np.sqrt(dot(rhs, rhs)))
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
        _check_residual(float(np.sqrt(dot(residual, residual))) / norm, tolerance)
    return phi, iterations


def _check_residual(achieved: float, tolerance: float) -> None:
    """One sentence unless a channel's relative residual came within ten times the tolerance."""
    if not achieved <= 10.0 * tolerance:
        raise SSSInputError(
            f"The voxel diffusion solve reached a relative residual of {achieved:.1e} only (asked for "
            f"{tolerance:.0e}); loosen the tolerance option or try another solver."
        )
