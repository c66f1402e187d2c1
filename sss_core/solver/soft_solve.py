"""The soft model's linear solve: the rescaled unknowns, in order of the exact D, by symmetric SOR with Chebyshev.

:mod:`sss_core.solver.soft` defines the model (D_T, its limits, the rescaling
u = z·e^s by the exact solve's tree, the path density); this module solves its
system for one channel (:func:`solve_channel`) and keeps what a change of T
alone can reuse (:class:`SoftRows`).

**The system is symmetric in disguise.** On the voxel graph of :mod:`sss_core.solver.graph` an edge joins u and
w = u + o when both are occupied, o is in the stencil and every voxel the segment between their centres crosses
is occupied (the crossed-voxel rule). Those crossed voxels are the same set seen from w with the offset −o, and
the stencil holds −o with o, so the graph is undirected; its cost c(u, w) = h·‖o‖·(κ(u) + κ(w))/2 is symmetric
too (``tests/core/test_soft_paths.py`` checks both). With A_T(u, w) = exp(−c(u, w)/T) (symmetric, 0 off the
edges) and Deg = diag(deg), W_T = Deg⁻¹ A_T, so W_Tᵀ = A_T Deg⁻¹ and

    (I − W_Tᵀ) z = b  ⇔  (Deg − A_T) Deg⁻¹ z = b  ⇔  K_T y = b,   K_T = Deg − A_T,   z = Deg·y.

The seeds enter b alone (b(v) = exp(−d_v/T) at a seed, 0 elsewhere: a walk passes a seed voxel like any other),
never K_T. K_T is symmetric with off-diagonals −A_T < 0 and row sums deg(v) − Σ_w e^(−c/T) ≥
deg(v)(1 − e^(−c_min/T)) > 0: strictly diagonally dominant, so a symmetric positive definite M-matrix
(K_T⁻¹ ≥ 0 entrywise; y ≥ 0, and 0 exactly on the parts of the graph no seed reaches). The backward solve of
the path density is the same matrix: (I − W_T) y' = e_t ⇔ K_T y' = Deg·e_t. K_T depends on the grid, κ and T
only, not on the light.

Why the solve still works on the rescaled, unsymmetric form: a Krylov method (CG, or algebraic multigrid as its
preconditioner) on K_T y = b minimises an error that its inner products weigh by y's own size, and y spans
e^(−D_T/T): 55 orders of e at T = 0.3 on the bunny at R=64, 720 at T = 0.01. It gets the bright voxels right and
the dark ones not at all. Measured (pyamg's smoothed aggregation with CG to a residual of 1e-13, marble bunny,
R=64, 2 shared cores): at T = 1, D_T off by up to 2e-6; at T = 0.3 by up to 4.7, and z negative (no D_T at all) in 668 voxel values;
and the hierarchy took 1.3–4.6 s to build per channel and T, the solve 0.2–1.2 s, against the few hundred ms of
the whole rescaled solve. In the rescaled unknowns every voxel is solved to the same relative accuracy.

**The solve.** Symmetric successive over-relaxation (a sweep over the voxels in order of the exact D, then one
back), from u = 1, with ω = 2/(1 + sqrt(1 − ρ²)) for the survival bound ρ = e^(−c_min/T) (at or a little above
the best ω, measured: 1.0–1.7 tried at T = 0.1–1), accelerated by Chebyshev's semi-iteration once the ratio of
two steps' changes has settled (:func:`_solve_rescaled`). The rescaled system is the diagonal similarity
F K̂ F⁻¹ of K̂ = Deg^(−1/2) K_T Deg^(−1/2) (F = e^s·Deg^(1/2)), and the similarity carries SSOR's splitting
with it, so the SSOR step's eigenvalues are those of K̂'s: real, in [0, 1), for 0 < ω < 2, which is what
Chebyshev's iteration needs. Steps whose own weight e^(−r/T)/deg is below e^(−80) are left out (at very small T
the system is then nearly the tree itself), and what they would have brought is measured against the solution
afterwards: the rescaled u grows as e^H along long paths, so a small coefficient can still carry a real term,
and then the solve is done again with every step. A few sweeps converge at small T (8–10 at T = 0.01); as T grows,
absorption per step weakens and more are needed (64 at T = 1 for marble's red at R=64, 88 without Chebyshev).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sss_core.solver.soft import SoftGraph

#: Gauss–Seidel stops when no value changes by more than this fraction in a sweep.
DEFAULT_TOLERANCE = 1e-12
#: Sweeps before the solve gives up (never reached below T = 10 on the project's materials).
MAX_SWEEPS = 100_000



@numba.njit(cache=True, nogil=True)
def tree_log_probability(phi: NDArray[np.float64], predecessor: NDArray[np.int64], degree: NDArray[np.int64],
                          backward: bool) -> NDArray[np.float64]:
    """H(v) = −ln P_ref of the tree path between v and its root (forward: seed → v; backward: v → root).

    Forward, each step p → v of the path costs ln deg(p); backward, each step v → p costs ln deg(v).
    Unreached nodes (phi = inf) get inf.
    """
    n = phi.shape[0]
    out = np.full(n, np.nan)
    stack = np.empty(n, dtype=np.int64)
    for v0 in range(n):
        if not np.isfinite(phi[v0]):
            out[v0] = np.inf
            continue
        top = 0
        v = v0
        while np.isnan(out[v]):
            p = predecessor[v]
            if p < 0:
                out[v] = 0.0
                break
            stack[top] = v
            top += 1
            v = p
            if top > n:
                raise RuntimeError("the predecessor links form a cycle")
        while top > 0:
            top -= 1
            v = stack[top]
            p = predecessor[v]
            out[v] = out[p] + np.log(degree[v] if backward else degree[p])
    return out


#: A step whose own weight e^(−r/T)/deg is below e^-80 (1.8e-35) is left out of the sweeps; the terms left out are
#: measured against the solution afterwards, and the solve is done again with every step if one counts
#: (:func:`solve_channel`). The measure is needed: the rescaling makes u grow as e^H along long paths (ln u reaches 127 on
#: the bunny at R=128), so a coefficient's size alone says nothing of its term's.
_NEGLIGIBLE_EXPONENT = -80.0


@numba.njit(cache=True, nogil=True)
def _ssor_pair(row_start: NDArray[np.int64], column: NDArray[np.int32], coefficient: NDArray[np.float64],
               rhs: NDArray[np.float64], relaxation: float, u: NDArray[np.float64]) -> float:
    """One symmetric SOR step in place: a sweep up the rows and one down; the largest relative change of a value."""
    reached = u.shape[0]
    change = 0.0
    for k in range(2 * reached):
        i = k if k < reached else 2 * reached - 1 - k
        total = rhs[i]
        for j in range(row_start[i], row_start[i + 1]):
            total += coefficient[j] * u[column[j]]
        value = u[i] + relaxation * (total - u[i])
        step = abs(value - u[i]) / max(abs(value), 1e-300)
        if step > change:
            change = step
        u[i] = value
    return change


#: Symmetric SOR steps are accelerated (:func:`_iterate`) once the ratio of two successive steps' changes is above
#: this and within :data:`_SETTLED` of the one before (measured on the bunny at R=64, T = 0.1–1: starting earlier,
#: from a ratio still rising, is slower).
_ACCELERATE_ABOVE = 0.05
_SETTLED = 0.05


@numba.njit(cache=True, nogil=True)
def _iterate(row_start: NDArray[np.int64], column: NDArray[np.int32], coefficient: NDArray[np.float64],
             local_rhs: NDArray[np.float64], relaxation: float, tolerance: float, max_sweeps: int,
             accelerate_above: float, settled: float, y: NDArray[np.float64]) -> int:
    """The iteration of :func:`_solve_rescaled` on rows already laid out, in place on ``y``; the sweeps taken or -1."""
    reached = y.shape[0]
    converged = -1
    work = np.empty(reached)
    previous = np.empty(reached)
    snapshot = np.empty(reached)
    last_change = -1.0
    last_ratio = -1.0
    sigma = -1.0  # < 0: plain SSOR steps
    gamma = 1.0
    omega_k = 1.0
    chebyshev_steps = 0
    may_accelerate = True
    best = np.inf
    since_best = 0
    for step in range(max_sweeps // 2):
        if sigma < 0.0:
            change = _ssor_pair(row_start, column, coefficient, local_rhs, relaxation, y)
            if change <= tolerance:
                converged = 2 * step + 2
                break
            if last_change > 0.0:
                ratio = change / last_change
                if may_accelerate and ratio > accelerate_above and last_ratio > 0.0 and ratio < 1.0 \
                        and abs(ratio - last_ratio) <= settled * ratio:
                    sigma = ratio / (2.0 - ratio)
                    gamma = 2.0 / (2.0 - ratio)
                    previous[:] = y
                    snapshot[:] = y
                last_ratio = ratio
            last_change = change
            continue
        work[:] = y
        _ssor_pair(row_start, column, coefficient, local_rhs, relaxation, work)
        if chebyshev_steps == 0:
            omega_k = 1.0
        elif chebyshev_steps == 1:
            omega_k = 1.0 / (1.0 - 0.5 * sigma * sigma)
        else:
            omega_k = 1.0 / (1.0 - 0.25 * sigma * sigma * omega_k)
        chebyshev_steps += 1
        change = 0.0
        for i in range(reached):
            value = omega_k * (gamma * work[i] + (1.0 - gamma) * y[i] - previous[i]) + previous[i]
            relative = abs(value - y[i]) / max(abs(value), 1e-300)
            if relative > change:
                change = relative
            previous[i] = y[i]
            y[i] = value
        if change <= tolerance:
            converged = 2 * step + 2
            break
        # Chebyshev's bound holds for the eigenvalues; where the rescaling makes the step far from normal (u spans
        # e^166 on the bunny at R=128) its polynomial can grow for a long while before it falls. Five steps without
        # a new least change: back to where it began, and plain steps to the end.
        if change < best:
            best = change
            since_best = 0
        else:
            since_best += 1
            if since_best >= 5:
                y[:] = snapshot
                sigma = -1.0
                may_accelerate = False
                last_change = -1.0
    return converged


@numba.njit(cache=True, nogil=True)
def _solve_rescaled(start: NDArray[np.int64], neighbour: NDArray[np.int64], cost: NDArray[np.float64],
                    phi: NDArray[np.float64], tree: NDArray[np.float64], predecessor: NDArray[np.int64],
                    degree: NDArray[np.int64], rhs: NDArray[np.float64], order: NDArray[np.int64], backward: bool,
                    temperature: float, relaxation: float, tolerance: float, max_sweeps: int,
                    cutoff: float, guess: NDArray[np.float64], accelerate_above: float = 0.05,
                    settled: float = 0.05) -> tuple[NDArray[np.float64], int, int]:
    """Symmetric SOR, Chebyshev-accelerated, on u(v) = rhs(v) + Σ_w a(v, w) u(w), the rescaled system of the module doc.

    a(v, w) = exp(−r/T + H(v) − H(w)) / deg(x) with r = c + phi(w) − phi(v) (0 on the tree's edge), x = w forward
    and v backward. The rows are laid out again in sweep order (``order``, the reached nodes first) with only the
    coefficients whose step weight e^(−r/T)/deg(x) is above e^cutoff, so a cold solve touches little more than the
    tree. Returns u (0 where phi is inf), the sweeps taken (-1 if it did not converge) and how many were left out.
    ``guess`` (``(n,)``, or ``(0,)`` for none) starts the sweeps nearer the answer, such as the solution at a nearby
    T; the iteration converges from any start.

    The iteration: symmetric SOR steps G (a sweep up the order of D, one down), whose eigenvalues lie in [0, ρ]
    with ρ < 1 since the system is a diagonal similarity of the symmetric positive definite (Deg − A) (module doc;
    the similarity carries SSOR's splitting with it). While the ratio of successive steps' changes still moves
    or is small, plain steps; once it has settled at q (an estimate of ρ), Chebyshev's semi-iteration on the
    extrapolated step γ(Gy + g) + (1 − γ)y, γ = 2/(2 − q), whose eigenvalues lie in [−σ, σ], σ = q/(2 − q):
    y ← ω_k (γ(Gy + g) + (1 − γ)y − y_prev) + y_prev, ω_1 = 1, ω_2 = 1/(1 − σ²/2), ω_k = 1/(1 − σ² ω_(k−1)/4).
    Its error falls by about σ/(1 + sqrt(1 − σ²)) a step instead of ρ; an eigenvalue above q (q too low) is
    still damped, only more slowly, since every eigenvalue of G is below 1. Each step is a combination of values
    at the same node, so the relative accuracy the rescaling gives every node is kept.
    """
    n = phi.shape[0]
    reached = 0
    while reached < n and np.isfinite(phi[order[reached]]):
        reached += 1
    position = np.full(n, -1, dtype=np.int64)
    for i in range(reached):
        position[order[i]] = i
    log_degree = np.empty(n)
    for v in range(n):
        log_degree[v] = np.log(max(degree[v], 1))
    row_start = np.zeros(reached + 1, dtype=np.int64)
    column = np.empty(neighbour.shape[0], dtype=np.int32)
    coefficient = np.empty(neighbour.shape[0])
    kept = 0
    dropped = 0
    inverse_t = 1.0 / temperature
    for i in range(reached):
        v = order[i]
        phi_v = phi[v]
        tree_v = tree[v]
        own = log_degree[v]
        for j in range(start[v], start[v + 1]):
            w = neighbour[j]
            p = position[w]
            if p < 0:
                continue
            reduced = 0.0 if w == predecessor[v] else max(cost[j] + phi[w] - phi_v, 0.0)
            weight = -reduced * inverse_t - (own if backward else log_degree[w])  # the step's weight, unscaled
            if weight > cutoff:
                column[kept] = p
                coefficient[kept] = np.exp(weight + tree_v - tree[w])
                kept += 1
            else:
                dropped += 1
        row_start[i + 1] = kept
    local_rhs = np.empty(reached)
    for i in range(reached):
        local_rhs[i] = rhs[order[i]]
    y = np.ones(reached)  # below the solution (u >= 1), unless a guess is given
    if guess.shape[0] == n:
        for i in range(reached):
            value = guess[order[i]]
            if value >= 1.0 and value < np.inf:
                y[i] = value
    converged = _iterate(row_start, column, coefficient, local_rhs, relaxation, tolerance, max_sweeps,
                         accelerate_above, settled, y)
    u = np.zeros(n)
    for i in range(reached):
        u[order[i]] = y[i]
    return u, converged, dropped


@numba.njit(cache=True, nogil=True)
def _rows_layout(start: NDArray[np.int64], neighbour: NDArray[np.int64], cost: NDArray[np.float64],
                 phi: NDArray[np.float64], tree: NDArray[np.float64], predecessor: NDArray[np.int64],
                 degree: NDArray[np.int64], order: NDArray[np.int64], backward: bool, column: NDArray[np.int32],
                 reduced: NDArray[np.float64], scale: NDArray[np.float64]) -> tuple[NDArray[np.int64], int]:
    """The rows of :func:`_solve_rescaled` without T: per kept slot its column, r and H(v) − H(w) − ln deg(x).

    ``order`` holds the reached nodes in sweep order. The coefficient at T is exp(scale − r/T) (:func:`_fill`).
    The slots are written into ``column``, ``reduced`` and ``scale`` (one entry per graph slot at least);
    returns the rows' starts and how many slots were kept.
    """
    n = phi.shape[0]
    reached = order.shape[0]
    position = np.full(n, -1, dtype=np.int64)
    for i in range(reached):
        position[order[i]] = i
    log_degree = np.empty(n)
    for v in range(n):
        log_degree[v] = np.log(max(degree[v], 1))
    row_start = np.zeros(reached + 1, dtype=np.int64)
    kept = 0
    for i in range(reached):
        v = order[i]
        phi_v = phi[v]
        tree_v = tree[v]
        own = log_degree[v]
        for j in range(start[v], start[v + 1]):
            w = neighbour[j]
            p = position[w]
            if p < 0:
                continue
            column[kept] = p
            reduced[kept] = 0.0 if w == predecessor[v] else max(cost[j] + phi[w] - phi_v, 0.0)
            scale[kept] = tree_v - tree[w] - (own if backward else log_degree[w])
            kept += 1
        row_start[i + 1] = kept
    return row_start, kept


@numba.njit(cache=True, nogil=True)
def _fill(reduced: NDArray[np.float64], scale: NDArray[np.float64], inverse_temperature: float,
          out: NDArray[np.float64]) -> None:
    """The rows' coefficients at one T: exp(scale − r/T), one pass."""
    for k in range(reduced.shape[0]):
        out[k] = np.exp(scale[k] - reduced[k] * inverse_temperature)


@dataclass(frozen=True, eq=False)
class ChannelRows:
    """One channel's rows in sweep order without T (:func:`_rows_layout`), and what sizes their smallest weight."""

    order: NDArray[np.int64]
    tree: NDArray[np.float64]
    row_start: NDArray[np.int64]
    column: NDArray[np.int32]
    reduced: NDArray[np.float64]
    scale: NDArray[np.float64]
    largest_reduced: float
    largest_log_degree: float
    #: The whole arrays ``column``, ``reduced`` and ``scale`` are the first slots of (one entry per graph slot).
    buffers: tuple[NDArray[np.int32], NDArray[np.float64], NDArray[np.float64]]

    def keeps_every_step(self, temperature: float) -> bool:
        """Whether every step's weight −r/T − ln deg is above e^-80, so that none would be left out at T."""
        return self.largest_reduced / temperature + self.largest_log_degree < -_NEGLIGIBLE_EXPONENT


def same_objects(first: tuple[object, ...], second: tuple[object, ...]) -> bool:
    """Whether two tuples hold the same objects, one by one (by identity, as the soft solve's kept inputs are told).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft_solve import same_objects
    >>> a = np.zeros(3)
    >>> same_objects((a,), (a,)), same_objects((a,), (a.copy(),)), same_objects((a,), ())
    (True, False, False)
    """
    return len(first) == len(second) and all(x is y for x, y in zip(first, second, strict=True))


class SoftRows:
    """What the soft solve keeps from one temperature to the next for the same graph and exact solve.

    The rescaled system's rows in sweep order, per channel, hold everything but T (the reduced costs r and the
    scale H(v) − H(w) − ln deg): a change of T alone (the window's slider) then fills each coefficient
    exp(scale − r/T) in one pass instead of laying the rows out again. Give the same object call after call
    (:func:`soft_node_values`, :func:`~sss_core.solver.soft_voxels.soft_optical_depth`): the inputs it was made
    for are recognised by identity, and other inputs lay the rows out afresh, so a stale row is never used.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft import SoftRows, graph_from_edges, soft_node_values
    >>> graph, _ = graph_from_edges(3, np.array([0, 1]), np.array([1, 2]), np.array([1.0, 2.0]))
    >>> rows = SoftRows()
    >>> first = soft_node_values(graph, np.array([0]), np.array([0.0]), temperature=1.0, rows=rows)
    >>> again = soft_node_values(graph, np.array([0]), np.array([0.0]), temperature=1.0, rows=rows)
    >>> bool(np.allclose(first, again, rtol=0, atol=1e-12)), len(rows.channels)
    (True, 1)
    """

    def __init__(self) -> None:
        self._owner: tuple[object, ...] = ()
        self.channels: dict[int, ChannelRows] = {}
        #: The rows of the inputs before, whose arrays the next layout writes into (fresh pages of tens of MB cost
        #: a light change about as much as the layout itself: 37 against 20 ms a channel on the bunny at R=64).
        self.spare: dict[int, ChannelRows] = {}
        #: What a caller derives once for its own inputs (the voxel layer: the graph's costs and the node arrays,
        #: with the grid's objects they came from), so that the same graph and exact solve come back next time.
        self.inputs: Any = None

    def for_inputs(self, owner: tuple[object, ...]) -> bool:
        """Whether the rows are for ``owner`` (compared by identity); if not, they are dropped and it becomes it."""
        if same_objects(owner, self._owner):
            return True
        self._owner, self.spare, self.channels = owner, self.channels or self.spare, {}
        return False


@numba.njit(cache=True, nogil=True)
def _largest_dropped_term(start: NDArray[np.int64], neighbour: NDArray[np.int64], cost: NDArray[np.float64],
                          phi: NDArray[np.float64], tree: NDArray[np.float64], predecessor: NDArray[np.int64],
                          degree: NDArray[np.int64], backward: bool, temperature: float, cutoff: float,
                          u: NDArray[np.float64]) -> float:
    """ln of the largest a(v, w)·u(w)/u(v) among the coefficients :func:`_solve_rescaled` left out (-inf if none)."""
    largest = -np.inf
    for v in range(phi.shape[0]):
        if not np.isfinite(phi[v]) or u[v] <= 0.0:
            continue
        log_v = np.log(u[v])
        for j in range(start[v], start[v + 1]):
            w = neighbour[j]
            if not np.isfinite(phi[w]) or u[w] <= 0.0:
                continue
            reduced = 0.0 if w == predecessor[v] else max(cost[j] + phi[w] - phi[v], 0.0)
            x = v if backward else w
            weight = -reduced / temperature - np.log(degree[x])
            if weight <= cutoff:
                largest = max(largest, weight + tree[v] - tree[w] + np.log(u[w]) - log_v)
    return largest


def _relaxation(graph: SoftGraph, channel: int, temperature: float) -> float:
    """SOR's factor ω = 2 / (1 + sqrt(1 − ρ²)) for ρ = exp(−c_min / T), a bound on the walk's survival per step.

    The system is a diagonal rescaling of a symmetric positive definite one ((Deg − A) y = b, A the symmetric
    exp(−c/T)), so SOR converges for 0 < ω < 2; the bound gives ω at or above the best one, where SOR is safest.
    At small T, ρ → 0 and ω → 1 (Gauss–Seidel, nearly exact in one sweep).
    """
    if graph.cost.shape[1] == 0:
        return 1.0
    survival = math.exp(-float(graph.cost[channel].min()) / temperature)
    return 2.0 / (1.0 + math.sqrt(max(1.0 - survival * survival, 0.0)))


@dataclass(frozen=True, eq=False)
class Rescaled:
    """One channel's rescaled solve: u, and the scale s = phi/T + H so that z = u·exp(−s)."""

    u: NDArray[np.float64]
    phi: NDArray[np.float64]
    tree: NDArray[np.float64]
    sweeps: int

    def log_z(self, temperature: float) -> NDArray[np.float64]:
        """ln z = ln u − phi/T − H; −inf where unreached."""
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.log(self.u) - self.phi / temperature - self.tree
        return np.where(np.isfinite(self.phi), out, -np.inf)


def layout_channel_rows(graph: SoftGraph, channel: int, phi: NDArray[np.float64], predecessor: NDArray[np.int64],
                        tree: NDArray[np.float64], backward: bool, spare: ChannelRows | None = None) -> ChannelRows:
    """One channel's rows without T (:func:`_rows_layout`), the reached nodes in order of the exact values.

    ``spare`` is rows no longer used (:attr:`SoftRows.spare`) whose arrays are written over when they fit.
    """
    order = np.argsort(phi, kind="stable")
    order = np.ascontiguousarray(order[: int(np.count_nonzero(np.isfinite(phi)))])
    slots = graph.neighbour.shape[0]
    if spare is not None and spare.buffers[0].shape[0] == slots:
        buffers = spare.buffers
    else:
        buffers = (np.empty(slots, dtype=np.int32), np.empty(slots), np.empty(slots))
    row_start, kept = _rows_layout(graph.start, graph.neighbour, np.ascontiguousarray(graph.cost[channel]), phi,
                                   tree, predecessor, graph.degree, order, backward, *buffers)
    column, reduced, scale = buffers[0][:kept], buffers[1][:kept], buffers[2][:kept]
    largest = float(reduced.max()) if reduced.size else 0.0
    return ChannelRows(order, tree, row_start, column, reduced, scale, largest,
                       float(np.log(max(int(graph.degree.max(initial=1)), 1))), buffers)


def _solve_rows(rows: ChannelRows, n_nodes: int, phi: NDArray[np.float64], rhs: NDArray[np.float64], temperature: float,
                relaxation: float, tolerance: float, guess: NDArray[np.float64] | None) -> Rescaled:
    """The iteration of :func:`_solve_rescaled` on kept rows (every step kept at this T), their coefficients filled."""
    coefficient = np.empty(len(rows.reduced))
    _fill(rows.reduced, rows.scale, 1.0 / temperature, coefficient)
    y = np.ones(len(rows.order))
    if guess is not None:
        start = guess[rows.order]
        usable = (start >= 1.0) & (start < np.inf)
        y[usable] = start[usable]
    sweeps = _iterate(rows.row_start, rows.column, coefficient, np.ascontiguousarray(rhs[rows.order]), relaxation,
                      tolerance, MAX_SWEEPS, _ACCELERATE_ABOVE, _SETTLED, y)
    u = np.zeros(n_nodes)
    u[rows.order] = y
    if sweeps < 0:
        raise RuntimeError(f"The soft solve did not converge in {MAX_SWEEPS} sweeps at T = {temperature:g}.")
    if not np.all(np.isfinite(u)):
        raise RuntimeError(f"The soft solve overflowed at T = {temperature:g}.")
    return Rescaled(u, phi, rows.tree, sweeps)


def solve_channel(graph: SoftGraph, channel: int, phi: NDArray[np.float64], predecessor: NDArray[np.int64],
           rhs: NDArray[np.float64], temperature: float, backward: bool, tolerance: float,
           tree: NDArray[np.float64] | None = None, guess: NDArray[np.float64] | None = None,
           rows: ChannelRows | None = None) -> Rescaled:
    """One channel's rescaled solve; on ``rows`` (laid out without T) when they keep every step at this T."""
    degree = graph.degree
    relaxation = _relaxation(graph, channel, temperature)
    if rows is not None and rows.keeps_every_step(temperature):
        return _solve_rows(rows, graph.n_nodes, phi, rhs, temperature, relaxation, tolerance, guess)
    if tree is None:
        tree = tree_log_probability(phi, predecessor, degree, backward)
    order = np.argsort(phi, kind="stable")
    cost = np.ascontiguousarray(graph.cost[channel])
    start = np.zeros(0) if guess is None else np.ascontiguousarray(guess, dtype=np.float64)
    u, sweeps, dropped = _solve_rescaled(graph.start, graph.neighbour, cost, phi, tree, predecessor, degree, rhs,
                                         order, backward, temperature, relaxation, tolerance, MAX_SWEEPS,
                                         _NEGLIGIBLE_EXPONENT, start, _ACCELERATE_ABOVE, _SETTLED)
    # A left-out step weighs below e^-80, but what it brings, a(v, w)·u(w) against u(v), depends on the solution:
    # it is measured, and if one reaches a tenth of the tolerance the solve is done again with every step.
    if sweeps > 0 and dropped > 0 and \
            _largest_dropped_term(graph.start, graph.neighbour, cost, phi, tree, predecessor, degree, backward,
                                  temperature, _NEGLIGIBLE_EXPONENT, u) > math.log(0.1 * tolerance):
        u, sweeps, _ = _solve_rescaled(graph.start, graph.neighbour, cost, phi, tree, predecessor, degree, rhs, order,
                                       backward, temperature, relaxation, tolerance, MAX_SWEEPS, -np.inf, u,
                                       _ACCELERATE_ABOVE, _SETTLED)
    if sweeps < 0:
        raise RuntimeError(f"The soft solve did not converge in {MAX_SWEEPS} sweeps at T = {temperature:g}.")
    if not np.all(np.isfinite(u)):
        raise RuntimeError(f"The soft solve overflowed at T = {temperature:g}.")
    return Rescaled(u, phi, tree, sweeps)


