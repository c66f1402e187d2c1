"""The ``soft`` radiance model: every path on the voxel graph, weighted by a random walk and its optical length.

The solver (:mod:`sss_core.solver.paths`) keeps the one path of least optical length.
This module sums over *all* paths of the same graph, at a temperature T ≥ 0
(Saerens, Achbany, Fouss and Yen, "Randomized shortest-path problems: two
related models", Neural Computation 21, 2009; Kivimäki, Shimbo and Saerens,
"Developments in the theory of randomized shortest paths with a comparison of
graph node distances", Physica A 393, 2014)::

    D_T(v) = −T · ln Σ_℘ P_ref(℘) · exp(−c(℘) / T),                                        (1)

the sum over every walk ℘ (revisits allowed) from a seed s to v, where

- c(℘) = d_s + Σ c(e) is the solver's optical length: the seed's starting value
  d_s = −ln(E_s / I) plus the edge costs of :mod:`sss_core.solver.graph`;
- P_ref(℘) = Π 1/deg(u) over the walk's steps u → w is the probability of the
  *reference random walk*, which steps from a node to each of its graph
  neighbours alike (deg(u) of them; the seed a walk starts from is given, not
  drawn). P_ref is stochastic on the graph: its rows sum to 1.

**The linear system.** With W_T(u, w) = P_ref(u, w) · exp(−c(u, w) / T) and
z(v) = exp(−D_T(v) / T), splitting each walk at its last step gives

    z(v) = b(v) + Σ_u z(u) W_T(u, v),   b(v) = exp(−d_v / T) at seeds, 0 elsewhere,

that is (I − W_Tᵀ) z = b, one sparse solve per channel. Every row of W_T sums
to at most exp(−c_min / T) < 1 when every edge costs something (κ > 0), so the
Neumann series Σ_n (W_Tᵀ)ⁿ b — which *is* the sum over walks by length —
converges for every T > 0, and so does Gauss–Seidel on the system (it is a
non-singular M-matrix).

**The limits.** As T → 0 the largest term dominates (1):
D_T = min_℘ [c(℘) − T ln P_ref(℘)] + O(T) → min_℘ c(℘) = D, the solver's
value: the paper's model exactly. T = 0 is therefore not solved at all; it is
the solver's D, bit for bit. At T = 1, z(v) = Σ_℘ P_ref(℘) Π e^(−c(e)) ·
E_s/I is the expected light that an *absorbing random walk* on the voxels
brings to v: a walker leaves each seed with the seed's light, steps to a
neighbour at random and survives each step with the probability e^(−c) of the
edge it takes; z(v) counts its visits to v. That is a discrete transport
(diffusion-like) solution on the same graph, and D_1 = −ln z. Above T = 1 the
costs count for less than the walk's spreading.

**Small T without underflow.** z(v) ≈ e^(−D(v)/T) underflows in float64 below
T ≈ D/700. The unknowns are therefore rescaled by the exact solve's tree::

    u(v) = z(v) · exp(s(v)),   s(v) = D(v) / T + H(v),   H(v) = −ln P_ref(tree path to v),

a diagonal similarity, so the solution is unchanged:
u(v) = b(v) e^(s(v)) + Σ_w u(w) W_T(w, v) e^(s(v) − s(w)). The new coefficients
are exp(−r / T + H(v) − H(w)) / deg(w) with the reduced cost
r = c(w, v) + D(w) − D(v) ≥ 0 (the triangle inequality of the exact D), and
the tree's own edge (w the predecessor of v) has r = 0 and coefficient exactly
1, so u(v) ≥ 1 at every reached voxel: the tree path alone contributes 1.
Then D_T = D + T·H − T·ln u, exact for every T > 0, and T·H, T·ln u → 0 with T.

**The path density.** For a picked voxel t, the expected number of times the
paths from the seeds to t pass through v is, splitting each such walk at each
of its visits to v (a walk through v k times counts k times),

    n(v) = z(v) · y(v) / z(t),   y(v) = Σ_{℘: v → t} P_ref(℘) exp(−c(℘) / T),

y the backward solve (I − W_T) y = e_t (rescaled the same way by the exact
distances to t and its tree). An edge u → w is used z(u) W_T(u, w) y(w) / z(t)
times. At T → 0 all the weight is on the best path: n is 1 on its voxels and 0
elsewhere, so it sums to the path's length in voxels; as T grows it widens
into the region the light crosses.

**The solve** (:mod:`sss_core.solver.soft_solve`): the system is a
symmetric M-matrix in disguise, solved on the rescaled unknowns by symmetric
SOR with Chebyshev's acceleration, in order of the exact D; the module says
why, and why not a Krylov method.

What T means in practice (docs/model.md says more): the walk's choices cost
T·ln deg per step and far from the seeds the walk diffuses, its light falling
as exp(−x·sqrt(2d·κ/(h·T))) per unit length on a lattice of 2d neighbours; so
the useful range of T scales with an edge's cost h·κ, and the model at a fixed
T depends on the grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.solver.soft_solve import (
    DEFAULT_TOLERANCE,
    ChannelRows,
    Rescaled,
    SoftRows,
    layout_channel_rows,
    solve_channel,
    tree_log_probability,
)
from sss_core.solver.threads import default_workers, worker_pool

if TYPE_CHECKING:
    pass

#: The highest temperature accepted: beyond it the walk's spreading swamps the costs and the solve slows down.
MAX_TEMPERATURE = 100.0


def check_temperature(value: object) -> float:
    """``value`` as a temperature T (a number from 0 to :data:`MAX_TEMPERATURE`), refused in one sentence otherwise.

    Examples
    --------
    >>> from sss_core.solver.soft import check_temperature
    >>> check_temperature(0.5)
    0.5
    >>> check_temperature(-1)
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The temperature must be a number from 0 to 100 (0 is the paper's model); got -1.
    """
    number = value
    if isinstance(number, bool) or not isinstance(number, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(number)) or not 0.0 <= float(number) <= MAX_TEMPERATURE:
        raise SSSInputError(f"The temperature must be a number from 0 to {MAX_TEMPERATURE:g} (0 is the paper's model); "
                            f"got {value!r}.")
    return float(number)


@dataclass(frozen=True, eq=False)
class SoftGraph:
    """An undirected graph in CSR form with per-channel edge costs: what the soft model solves on.

    Parameters
    ----------
    start : numpy.ndarray
        ``(n + 1,)`` node u's neighbours are ``neighbour[start[u]:start[u + 1]]``.
    neighbour : numpy.ndarray
        ``(s,)`` node ids; every edge appears in both of its rows.
    cost : numpy.ndarray
        ``(C, s)`` the cost of each slot's edge per channel (the same in both rows), > 0.
    """

    start: NDArray[np.int64]
    neighbour: NDArray[np.int64]
    cost: NDArray[np.float64]

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(len(self.start) - 1)

    @property
    def degree(self) -> NDArray[np.int64]:
        """``(n,)`` the number of neighbours of each node: the reference walk steps to each with 1/degree."""
        return np.diff(self.start)

    @property
    def tail(self) -> NDArray[np.int64]:
        """``(s,)`` the node whose row each slot is in."""
        return np.repeat(np.arange(self.n_nodes, dtype=np.int64), self.degree)


def graph_from_edges(n_nodes: int, edge_from: NDArray[np.integer], edge_to: NDArray[np.integer],
                     edge_cost: NDArray[np.floating]) -> tuple[SoftGraph, NDArray[np.int64]]:
    """A one-channel :class:`SoftGraph` from an edge list, and the edge of each slot.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft import graph_from_edges
    >>> graph, edge = graph_from_edges(3, np.array([0, 1]), np.array([1, 2]), np.array([1.0, 2.0]))
    >>> graph.degree.tolist(), graph.neighbour.tolist(), edge.tolist()
    ([1, 2, 1], [1, 0, 2, 1], [0, 0, 1, 1])
    """
    edge_from = np.asarray(edge_from, dtype=np.int64)
    edge_to = np.asarray(edge_to, dtype=np.int64)
    costs = np.asarray(edge_cost, dtype=np.float64).reshape(-1)
    tails = np.concatenate([edge_from, edge_to])
    heads = np.concatenate([edge_to, edge_from])
    edges = np.concatenate([np.arange(len(costs))] * 2).astype(np.int64)
    order = np.lexsort((heads, tails))
    start = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(tails, minlength=n_nodes), out=start[1:])
    return SoftGraph(start, heads[order], costs[edges[order]][None, :]), edges[order]


def exact_tree(graph: SoftGraph, seed_nodes: NDArray[np.integer], seed_values: NDArray[np.floating]
               ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The exact values min over seeds of [d_s + τ] and predecessors ``(C, n)`` by scipy's Dijkstra (small graphs).

    Predecessors are node ids, -1 at a seed that is its own best and where nothing is reached.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft import exact_tree, graph_from_edges
    >>> graph, _ = graph_from_edges(3, np.array([0, 1]), np.array([1, 2]), np.array([1.0, 2.0]))
    >>> value, pred = exact_tree(graph, np.array([0]), np.array([[0.5]]))
    >>> value.tolist(), pred.tolist()
    ([[0.5, 1.5, 3.5]], [[-1, 0, 1]])
    """
    import scipy.sparse
    from scipy.sparse.csgraph import dijkstra

    seed_nodes = np.asarray(seed_nodes, dtype=np.int64)
    values = _seed_values(seed_values, len(seed_nodes), graph.cost.shape[0])
    n = graph.n_nodes
    out = np.empty((graph.cost.shape[0], n))
    pred = np.empty((graph.cost.shape[0], n), dtype=np.int64)
    offset = 1.0 - min(0.0, float(values.min())) if values.size else 1.0  # scipy drops explicit zeros
    for c in range(graph.cost.shape[0]):
        rows = np.concatenate([graph.tail, np.full(len(seed_nodes), n)])
        cols = np.concatenate([graph.neighbour, seed_nodes])
        weights = np.concatenate([graph.cost[c], values[:, c] + offset])
        matrix = scipy.sparse.csr_matrix((weights, (rows, cols)), shape=(n + 1, n + 1))
        dist, found = dijkstra(matrix, indices=n, return_predecessors=True)
        out[c] = dist[:n] - offset
        pred[c] = np.where((found[:n] == n) | (found[:n] < 0), -1, found[:n])
    return out, pred


def _seed_values(seed_values: NDArray[np.floating], k: int, n_channels: int) -> NDArray[np.float64]:
    values = np.asarray(seed_values, dtype=np.float64)
    if values.ndim == 1:
        values = np.repeat(values[:, None], n_channels, axis=1)
    if values.shape != (k, n_channels):
        raise SSSInputError(f"The seed values must be (k,) or (k, {n_channels}); got {values.shape}.")
    return values


def _forward(graph: SoftGraph, seed_nodes: NDArray[np.int64], values: NDArray[np.float64], temperature: float,
             exact: NDArray[np.float64], predecessor: NDArray[np.int64], tolerance: float,
             guess: NDArray[np.float64] | None = None, rows: SoftRows | None = None) -> list[Rescaled]:
    """The forward rescaled solve of every channel, channels side by side on the solver's threads.

    ``guess`` is a ``(C, n)`` D_T to start from (at a nearby T): u = exp((D − guess)/T + H). ``rows`` keeps each
    channel's rows without T for the next call on the same graph and exact solve (:class:`SoftRows`).
    """
    kept: dict[int, ChannelRows] | None = None
    spare: dict[int, ChannelRows] = {}
    if rows is not None:
        rows.for_inputs((graph, exact, predecessor))
        kept, spare = rows.channels, rows.spare

    def one(c: int) -> Rescaled:
        phi = exact[c]
        channel_rows = kept.get(c) if kept is not None else None
        if channel_rows is not None:
            tree = channel_rows.tree
        else:
            tree = tree_log_probability(phi, predecessor[c], graph.degree, False)
            if kept is not None:
                channel_rows = kept[c] = layout_channel_rows(graph, c, phi, predecessor[c], tree, False,
                                                             spare.pop(c, None))
        rhs = np.zeros(graph.n_nodes)
        # b(v) e^{s(v)} = exp(−(d_v − D(v))/T + H(v)); 1 at a seed that is its own best.
        np.add.at(rhs, seed_nodes, np.exp(-(values[:, c] - phi[seed_nodes]) / temperature + tree[seed_nodes]))
        start = None
        if guess is not None:
            with np.errstate(invalid="ignore", over="ignore"):
                start = np.exp((phi - guess[c]) / temperature + tree)
        return solve_channel(graph, c, phi, predecessor[c], rhs, temperature, False, tolerance, tree, start, channel_rows)

    channels = range(graph.cost.shape[0])
    if len(channels) == 1 or default_workers() == 1:
        return [one(c) for c in channels]
    # One thread per channel: on 2 cores, three channels on two threads leave one core idle while the last runs
    # alone (measured on the bunny at R=64: 201 -> 182 ms at T = 1, 56 -> 47 at 0.01).
    return list(worker_pool(max(default_workers(), len(channels))).map(one, channels))


def soft_node_values(graph: SoftGraph, seed_nodes: NDArray[np.integer], seed_values: NDArray[np.floating], *,
                     temperature: float, exact: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None,
                     tolerance: float = DEFAULT_TOLERANCE, guess: NDArray[np.floating] | None = None,
                     rows: SoftRows | None = None) -> NDArray[np.float64]:
    """D_T of (1) at every node, ``(C, n)``; inf where no path reaches.

    Parameters
    ----------
    graph : SoftGraph
    seed_nodes : numpy.ndarray
        ``(k,)`` distinct seed nodes.
    seed_values : numpy.ndarray
        ``(k,)`` or ``(k, C)`` their starting values d_s.
    temperature : float
        T ≥ 0; 0 gives the exact shortest-path values.
    exact : tuple of numpy.ndarray, optional
        ``(values, predecessors)``, each ``(C, n)``, of the exact shortest paths from the same seeds (node ids, -1 at
        roots); computed with scipy's Dijkstra (:func:`exact_tree`) when not given.
    tolerance : float, default: 1e-12
        The relative change of a sweep below which the sweeps stop.
    guess : numpy.ndarray, optional
        ``(C, n)`` D_T at a nearby temperature to start from: the same answer in a few fewer sweeps (a slider's step).
    rows : SoftRows, optional
        Kept from one call to the next with the same ``graph`` and ``exact`` (the same objects): a change of T
        alone then skips laying the rows out.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft import graph_from_edges, soft_node_values
    >>> graph, _ = graph_from_edges(2, np.array([0]), np.array([1]), np.array([1.0]))
    >>> # Two nodes, one edge: walks 0 → 1, 0 → 1 → 0 → 1, ... each step with P = 1: z(1) = e^-1 / (1 − e^-2).
    >>> value = soft_node_values(graph, np.array([0]), np.array([0.0]), temperature=1.0)[0, 1]
    >>> bool(abs(value - (1.0 + np.log(1.0 - np.exp(-2.0)))) < 1e-12)
    True
    """
    temperature = check_temperature(temperature)
    seed_nodes = np.asarray(seed_nodes, dtype=np.int64)
    values = _seed_values(seed_values, len(seed_nodes), graph.cost.shape[0])
    if len(np.unique(seed_nodes)) != len(seed_nodes):
        raise SSSInputError("Each seed node may be given once.")
    if exact is None:
        exact = exact_tree(graph, seed_nodes, values)
    if temperature == 0.0:
        return np.array(exact[0], dtype=np.float64)
    _check_costs(graph)
    start = None if guess is None else np.asarray(guess, dtype=np.float64).reshape(exact[0].shape)
    solved = _forward(graph, seed_nodes, values, temperature, exact[0], exact[1], tolerance, start, rows)
    return np.stack([-temperature * part.log_z(temperature) for part in solved])


def _check_costs(graph: SoftGraph) -> None:
    if graph.cost.size and not (np.all(np.isfinite(graph.cost)) and graph.cost.min() > 0):
        raise SSSInputError("The soft radiance model needs every edge to cost something (a positive attenuation κ); "
                            "choose another material or the paper model.")


@dataclass(frozen=True, eq=False)
class PathUse:
    """How the paths from the seeds to one node use the graph, at one temperature, per channel.

    Parameters
    ----------
    target : int
        The picked node.
    visits : numpy.ndarray
        ``(C, n)`` the expected number of times a path to ``target`` passes through each node (1 at ``target``
        itself and at T → 0 on the best path).
    slot_use : numpy.ndarray
        ``(C, s)`` the expected number of times it steps along each slot's edge, from the slot's row to its
        neighbour.
    """

    target: int
    visits: NDArray[np.float64]
    slot_use: NDArray[np.float64]


def soft_path_use(graph: SoftGraph, seed_nodes: NDArray[np.integer], seed_values: NDArray[np.floating], target: int,
                  *, temperature: float, exact: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None,
                  target_tree: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None,
                  tolerance: float = DEFAULT_TOLERANCE) -> PathUse:
    """The path density of the module doc: visits per node and use per edge of the paths to ``target``.

    ``exact`` is as in :func:`soft_node_values`; ``target_tree`` the same for the distances *to* ``target``
    (a solve from ``target`` alone at 0, the costs being symmetric), computed with scipy when not given.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft import graph_from_edges, soft_path_use
    >>> graph, _ = graph_from_edges(3, np.array([0, 1]), np.array([1, 2]), np.array([1.0, 1.0]))
    >>> use = soft_path_use(graph, np.array([0]), np.array([0.0]), 2, temperature=0.0)
    >>> use.visits.tolist(), use.slot_use.tolist()  # T = 0: the best path 0 → 1 → 2, once each
    ([[1.0, 1.0, 1.0]], [[1.0, 0.0, 1.0, 0.0]])
    """
    temperature = check_temperature(temperature)
    seed_nodes = np.asarray(seed_nodes, dtype=np.int64)
    n_channels = graph.cost.shape[0]
    values = _seed_values(seed_values, len(seed_nodes), n_channels)
    if not 0 <= int(target) < graph.n_nodes:
        raise SSSInputError(f"The picked node {target} is not in the graph of {graph.n_nodes} nodes.")
    target = int(target)
    if exact is None:
        exact = exact_tree(graph, seed_nodes, values)
    if not np.all(np.isfinite(exact[0][:, target])):
        raise SSSInputError("No light path reaches the picked voxel; pick one in a part of the object the light "
                            "reaches.")
    if target_tree is None:
        target_tree = exact_tree(graph, np.array([target]), np.zeros((1, n_channels)))
    tail = graph.tail
    if temperature == 0.0:
        visits = np.zeros((n_channels, graph.n_nodes))
        use = np.zeros((n_channels, len(graph.neighbour)))
        for c in range(n_channels):
            node = target
            visits[c, node] = 1.0
            while exact[1][c, node] >= 0:
                previous = int(exact[1][c, node])
                visits[c, previous] += 1.0
                use[c, (tail == previous) & (graph.neighbour == node)] += 1.0
                node = previous
        return PathUse(target, visits, use)
    _check_costs(graph)
    forward = _forward(graph, seed_nodes, values, temperature, exact[0], exact[1], tolerance)
    visits = np.empty((n_channels, graph.n_nodes))
    use = np.empty((n_channels, len(graph.neighbour)))
    for c in range(n_channels):
        rhs = np.zeros(graph.n_nodes)
        rhs[target] = 1.0
        backward = solve_channel(graph, c, target_tree[0][c], target_tree[1][c], rhs, temperature, True, tolerance)
        log_z, log_y = forward[c].log_z(temperature), backward.log_z(temperature)
        visits[c] = np.exp(log_z + log_y - log_z[target])
        log_step = -graph.cost[c] / temperature - np.log(graph.degree[tail])
        use[c] = np.exp(log_z[tail] + log_step + log_y[graph.neighbour] - log_z[target])
    return PathUse(target, visits, use)
