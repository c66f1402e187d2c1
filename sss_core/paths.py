"""Exact multi-source shortest optical paths on the voxel graph (numba).

For every channel c and occupied voxel v the solver returns

    D_c(v) = min over seeds s of [ d_s + τ_c(s → v) ],   d_s = −ln(E_s / I),

with τ the shortest-path cost of :mod:`sss_core.graph`, and the predecessor of
v on that path, so the light path of any voxel can be traced back to its seed.
This is exactly Dijkstra from a virtual super-source joined to every seed by an
edge of weight d_s.

Two exact algorithms are used:

``buckets`` (default when it applies)
    A bucket queue whose bucket width Δ is just below the lightest edge of the
    graph, h · min κ. Every node whose tentative value lies in the lowest
    non-empty bucket is already final: any other path to it passes an unsettled
    node, whose value is at least the bucket's lower end, and then an edge of
    at least Δ. So a whole bucket is settled without ordering it, and each
    queue operation is O(1). The buckets are circular (the live range spans at
    most one heaviest edge), and seeds enter when the sweep reaches their value.
``heap``
    Dijkstra with a binary heap and lazy deletion. Used when some κ is 0 (Δ
    would be 0) or the edge weights span too many buckets.

Channels are independent and run in parallel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.graph import linear_offsets, stencil

Algorithm = Literal["auto", "buckets", "heap"]

#: Beyond this many circular buckets the heap is used instead.
MAX_BUCKETS = 1 << 22


@dataclass(frozen=True, eq=False)
class OpticalPaths:
    """Solver output, stored channel-first.

    Parameters
    ----------
    depth_by_channel : numpy.ndarray
        ``(C, nx, ny, nz)`` float64 D; inf where unreachable or empty.
    predecessor_by_channel : numpy.ndarray
        ``(C, nx, ny, nz)`` int32 linear index of the previous voxel on the
        path; -1 at seeds, empty voxels and unreachable ones.
    algorithm : str
        "buckets" or "heap".
    """

    depth_by_channel: NDArray[np.float64]
    predecessor_by_channel: NDArray[np.int32]
    algorithm: str

    @property
    def optical_depth(self) -> NDArray[np.float64]:
        """D as ``(nx, ny, nz, C)`` (a view)."""
        return np.moveaxis(self.depth_by_channel, 0, -1)

    @property
    def predecessor(self) -> NDArray[np.int32]:
        """Predecessors as ``(nx, ny, nz, C)`` (a view)."""
        return np.moveaxis(self.predecessor_by_channel, 0, -1)


@numba.njit(cache=True, nogil=True, inline="always")
def _edge_weights(kappa: NDArray[np.float64], p: np.int64, lengths: NDArray[np.float64],
                  out: NDArray[np.float64]) -> None:
    """Per-offset edge weights from a voxel of a homogeneous medium (κ(u) = κ(v))."""
    for k in range(lengths.shape[0]):
        out[k] = lengths[k] * kappa[p]


@numba.njit(cache=True, nogil=True)
def _grow_pool(entry_node: NDArray[np.int64], entry_next: NDArray[np.int64],
               used: np.int64) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Twice the room for bucket entries, keeping the first ``used``."""
    grown_node = np.empty(2 * entry_node.shape[0], dtype=np.int64)
    grown_next = np.empty(2 * entry_node.shape[0], dtype=np.int64)
    grown_node[:used] = entry_node[:used]
    grown_next[:used] = entry_next[:used]
    return grown_node, grown_next


@numba.njit(cache=True, nogil=True)
def _solve_buckets(
    state: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    delta: float,
    n_buckets: int,
    homogeneous: bool,
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
) -> None:
    """Dial-style bucket queue with width delta <= lightest edge; n_buckets is a power of two.

    state: 0 empty voxel, 1 open, 2 settled (changed in place).
    """
    inv_delta = 1.0 / delta
    mask = n_buckets - 1
    for i in range(state.shape[0]):
        if state[i] == 0:
            dist[i] = -np.inf
    head = np.full(n_buckets, -1, dtype=np.int64)
    entry_node = np.empty(max(1024, 2 * seed_index.shape[0] + state.shape[0] // 8), dtype=np.int64)
    entry_next = np.empty_like(entry_node)
    used = np.int64(0)
    live = 0
    batch = np.empty(4096, dtype=np.int64)
    weights = np.empty(steps.shape[0])
    if homogeneous and seed_index.shape[0] > 0:
        _edge_weights(kappa, seed_index[0], lengths, weights)

    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if seed_depth[i] < dist[s]:
            dist[s] = seed_depth[i]
    order = np.argsort(seed_depth)
    next_seed = 0
    n_seeds = order.shape[0]
    current = np.int64(0)
    if n_seeds > 0:
        current = np.int64(seed_depth[order[0]] * inv_delta)
    while next_seed < n_seeds or live > 0:
        if live == 0:
            # Nothing queued: jump straight to the next seed's bucket.
            b = np.int64(seed_depth[order[next_seed]] * inv_delta)
            if b > current:
                current = b
        # Seeds whose value falls in this bucket join now, unless a neighbour already beat them.
        while next_seed < n_seeds and np.int64(seed_depth[order[next_seed]] * inv_delta) <= current:
            i = order[next_seed]
            next_seed += 1
            s = seed_index[i]
            if state[s] == 1 and pred[s] == -1 and dist[s] == seed_depth[i]:
                if used == entry_node.shape[0]:
                    entry_node, entry_next = _grow_pool(entry_node, entry_next, used)
                entry_node[used] = s
                entry_next[used] = head[current & mask]
                head[current & mask] = used
                used += 1
                live += 1
        # Everything in this bucket is final: take it all, then relax in memory order for locality.
        slot = current & mask
        if live > batch.shape[0]:
            batch = np.empty(2 * live, dtype=np.int64)  # room for every queued entry, so none below
        m = 0
        while head[slot] >= 0:
            e = head[slot]
            head[slot] = entry_next[e]
            live -= 1
            p = entry_node[e]
            if state[p] != 1:
                continue
            state[p] = 2
            batch[m] = p
            m += 1
        if m > 1:
            batch[:m].sort()
        for j in range(m):
            p = batch[j]
            # Grow the pool here, not in the loop below: a possible reallocation inside the hot loop
            # keeps numba from hoisting the arrays' data pointers and costs about half the solve.
            if used + steps.shape[0] > entry_node.shape[0]:
                entry_node, entry_next = _grow_pool(entry_node, entry_next, used)
            d = dist[p]
            kp = kappa[p]
            for k in range(steps.shape[0]):
                q = p + steps[k]
                # No state check: empty voxels hold -inf and settled ones their final value, so the
                # comparison below rejects both; one load fewer per edge is about a fifth of the solve.
                if homogeneous:
                    nd = d + weights[k]
                else:
                    nd = d + lengths[k] * (kp + kappa[q]) * 0.5
                if nd < dist[q]:
                    dist[q] = nd
                    pred[q] = p
                    b = np.int64(nd * inv_delta)
                    if b <= current:
                        b = current + 1  # rounding can put a value a hair below the next bucket
                    target = b & mask
                    entry_node[used] = q
                    entry_next[used] = head[target]
                    head[target] = used
                    used += 1
                    live += 1
        if live == 0 and next_seed >= n_seeds:
            break
        current += 1
    for i in range(state.shape[0]):
        if state[i] == 0:
            dist[i] = np.inf


@numba.njit(cache=True, nogil=True)
def _grow_heap(keys: NDArray[np.float64], nodes: NDArray[np.int64],
               size: np.int64) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    grown_keys = np.empty(2 * keys.shape[0])
    grown_nodes = np.empty(2 * keys.shape[0], dtype=np.int64)
    grown_keys[:size] = keys[:size]
    grown_nodes[:size] = nodes[:size]
    return grown_keys, grown_nodes


@numba.njit(cache=True, nogil=True, inline="always")
def _sift_up(key: float, node: np.int64, size: np.int64, keys: NDArray[np.float64], nodes: NDArray[np.int64]) -> None:
    """Insert at position size (the caller guarantees room) and restore the heap order."""
    c = size
    while c > 0:
        parent = (c - 1) >> 1
        if keys[parent] <= key:
            break
        keys[c] = keys[parent]
        nodes[c] = nodes[parent]
        c = parent
    keys[c] = key
    nodes[c] = node


@numba.njit(cache=True, nogil=True)
def _solve_heap(
    state: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
) -> None:
    """Dijkstra with a binary heap and lazy deletion (any κ >= 0)."""
    keys = np.empty(max(1024, seed_index.shape[0] + state.shape[0] // 8))
    nodes = np.empty(keys.shape[0], dtype=np.int64)
    size = np.int64(0)
    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if seed_depth[i] < dist[s]:
            dist[s] = seed_depth[i]
    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if dist[s] == seed_depth[i]:
            if size == keys.shape[0]:
                keys, nodes = _grow_heap(keys, nodes, size)
            _sift_up(seed_depth[i], s, size, keys, nodes)
            size += 1
    while size > 0:
        d = keys[0]
        p = nodes[0]
        size -= 1
        last_key = keys[size]
        last_node = nodes[size]
        c = 0
        while True:
            child = 2 * c + 1
            if child >= size:
                break
            if child + 1 < size and keys[child + 1] < keys[child]:
                child += 1
            if keys[child] >= last_key:
                break
            keys[c] = keys[child]
            nodes[c] = nodes[child]
            c = child
        if size > 0:
            keys[c] = last_key
            nodes[c] = last_node
        if state[p] != 1 or d > dist[p]:
            continue
        state[p] = 2
        if size + steps.shape[0] > keys.shape[0]:
            keys, nodes = _grow_heap(keys, nodes, size)
        kp = kappa[p]
        for k in range(steps.shape[0]):
            q = p + steps[k]
            if state[q] != 1:
                continue
            nd = d + lengths[k] * (kp + kappa[q]) * 0.5
            if nd < dist[q]:
                dist[q] = nd
                pred[q] = p
                _sift_up(nd, q, size, keys, nodes)
                size += 1


@numba.njit(cache=True, parallel=True)
def _solve_channels(
    occupancy: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    deltas: NDArray[np.float64],
    n_buckets: NDArray[np.int64],
    homogeneous: bool,
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
) -> None:
    for c in numba.prange(kappa.shape[0]):
        state = occupancy.copy()
        if deltas[c] > 0:
            _solve_buckets(state, kappa[c], steps, lengths, seed_index, seed_depth[c], deltas[c], n_buckets[c],
                           homogeneous, dist[c], pred[c])
        else:
            _solve_heap(state, kappa[c], steps, lengths, seed_index, seed_depth[c], dist[c], pred[c])


@dataclass(frozen=True, eq=False)
class Medium:
    """The graph and its edge weights prepared for solving, reusable across light changes.

    Build it with :func:`prepare_medium`; it depends on the grid, κ and the
    neighbourhood only, so moving the light reuses it.
    """

    shape: tuple[int, int, int]
    occupancy: NDArray[np.uint8]
    kappa: NDArray[np.float64]
    steps: NDArray[np.int64]
    lengths: NDArray[np.float64]
    deltas: NDArray[np.float64]
    n_buckets: NDArray[np.int64]
    homogeneous: bool
    algorithm: str

    @property
    def n_channels(self) -> int:
        """Number of channels C."""
        return int(self.kappa.shape[0])


def prepare_medium(
    occupancy: NDArray[np.bool_],
    kappa: NDArray[np.floating],
    voxel_size: float,
    *,
    neighbourhood: int = 26,
    algorithm: Algorithm = "auto",
) -> Medium:
    """Validate a grid and κ field and choose the algorithm (see :func:`shortest_optical_paths`)."""
    occupancy = np.asarray(occupancy, dtype=bool)
    if occupancy.ndim != 3:
        raise SSSInputError(f"The occupancy grid must be 3-D; got shape {occupancy.shape}.")
    if occupancy[[0, -1]].any() or occupancy[:, [0, -1]].any() or occupancy[:, :, [0, -1]].any():
        raise SSSInputError("The occupancy grid must have an empty outer layer of voxels (padding).")
    kappa = np.asarray(kappa, dtype=np.float64)
    if kappa.ndim == 3:
        kappa = kappa[..., None]
    if kappa.shape[:3] != occupancy.shape:
        raise SSSInputError(f"The kappa field {kappa.shape} does not match the grid {occupancy.shape}.")
    if not np.all(np.isfinite(kappa)) or np.any(kappa < 0):
        raise SSSInputError("The attenuation coefficient must be finite and non-negative everywhere.")
    if not np.isfinite(voxel_size) or voxel_size <= 0:
        raise SSSInputError(f"The voxel size must be positive; got {voxel_size}.")
    if algorithm not in ("auto", "buckets", "heap"):
        raise SSSInputError(f"Unknown solver algorithm '{algorithm}'; use auto, buckets or heap.")
    n_channels = kappa.shape[3]
    offsets = stencil(neighbourhood)
    steps = linear_offsets(occupancy.shape, offsets)
    lengths = voxel_size * np.linalg.norm(offsets, axis=1)
    occ_flat = np.ascontiguousarray(occupancy.reshape(-1), dtype=np.uint8)
    kappa_cf = np.ascontiguousarray(np.moveaxis(kappa, -1, 0)).reshape(n_channels, -1)  # no copy if channel-first
    deltas = np.zeros(n_channels)
    n_buckets = np.zeros(n_channels, dtype=np.int64)
    used, homogeneous = "heap", False
    if algorithm != "heap" and occ_flat.any():
        inside = kappa_cf[:, occupancy.reshape(-1)]
        k_min, k_max = inside.min(axis=1), inside.max(axis=1)
        lightest = lengths.min() * k_min
        heaviest = lengths.max() * k_max
        spans = np.divide(heaviest, lightest, out=np.full(n_channels, np.inf), where=lightest > 0)
        fits = (lightest > 0) & (spans + 3 < MAX_BUCKETS)
        if not fits.all() and algorithm == "buckets":
            raise SSSInputError("The bucket solver needs every κ > 0 and a moderate κ contrast; use 'heap'.")
        if fits.all():
            deltas = lightest * (1.0 - 1e-9)
            n_buckets = (2 ** np.ceil(np.log2(np.floor(heaviest / deltas) + 3))).astype(np.int64)
            used = "buckets"
            homogeneous = bool(np.all(k_min == k_max))
    return Medium(occupancy.shape, occ_flat, kappa_cf, steps, lengths, deltas, n_buckets, homogeneous, used)


def solve_medium(medium: Medium, seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating]) -> OpticalPaths:
    """Shortest optical paths from seeds through a prepared medium."""
    n_channels = medium.n_channels
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    seed_depth = np.asarray(seed_depth, dtype=np.float64)
    if seed_depth.ndim == 1:
        seed_depth = np.repeat(seed_depth[:, None], n_channels, axis=1)
    if seed_depth.shape != (len(seed_index), n_channels):
        raise SSSInputError(f"seed_depth must be (k,) or (k, {n_channels}); got {seed_depth.shape}.")
    if len(seed_index) and (seed_index.min() < 0 or seed_index.max() >= medium.occupancy.size):
        raise SSSInputError("A seed index lies outside the grid.")
    if len(seed_index) and not medium.occupancy[seed_index].all():
        raise SSSInputError("A seed lies in an empty voxel; seeds must be occupied voxels.")
    if not np.all(np.isfinite(seed_depth)):
        raise SSSInputError("Seed depths must be finite; a seed with no light should be left out.")
    size = medium.occupancy.size
    dist = np.full((n_channels, size), np.inf)
    pred = np.full((n_channels, size), -1, dtype=np.int32)
    _solve_channels(medium.occupancy, medium.kappa, medium.steps, medium.lengths, seed_index,
                    np.ascontiguousarray(seed_depth.T), medium.deltas, medium.n_buckets, medium.homogeneous,
                    dist, pred)
    return OpticalPaths(dist.reshape(n_channels, *medium.shape), pred.reshape(n_channels, *medium.shape),
                        medium.algorithm)


def shortest_optical_paths(
    occupancy: NDArray[np.bool_],
    kappa: NDArray[np.floating],
    voxel_size: float,
    seed_index: NDArray[np.integer],
    seed_depth: NDArray[np.floating],
    *,
    neighbourhood: int = 26,
    algorithm: Algorithm = "auto",
) -> OpticalPaths:
    """Solve the multi-source shortest optical paths for every channel.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool with an empty outer layer.
    kappa : numpy.ndarray
        ``(nx, ny, nz, C)`` attenuation per voxel and channel in mm⁻¹ (non-negative).
    voxel_size : float
        h in mm.
    seed_index : numpy.ndarray
        ``(k,)`` linear indices of seed voxels (occupied).
    seed_depth : numpy.ndarray
        ``(k,)`` or ``(k, C)`` initial optical depth −ln(E_s / I) of each seed.
    neighbourhood : {6, 18, 26}, default: 26
    algorithm : {"auto", "buckets", "heap"}, default: "auto"

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.paths import shortest_optical_paths
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> kappa = np.full((7, 3, 3, 1), 0.5)
    >>> seed = np.ravel_multi_index((1, 1, 1), occ.shape)
    >>> paths = shortest_optical_paths(occ, kappa, 2.0, np.array([seed]), np.array([0.0]), neighbourhood=6)
    >>> paths.optical_depth[1:6, 1, 1, 0]
    array([0., 1., 2., 3., 4.])
    """
    medium = prepare_medium(occupancy, kappa, voxel_size, neighbourhood=neighbourhood, algorithm=algorithm)
    return solve_medium(medium, seed_index, seed_depth)


def trace_path(paths: OpticalPaths, voxel: int, *, channel: int = 0) -> NDArray[np.int64]:
    """Linear indices of the voxels on the light path from ``voxel`` back to its seed.

    The first element is ``voxel``, the last the seed. Empty when the voxel is
    unreachable or empty.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.paths import shortest_optical_paths, trace_path
    >>> occ = np.zeros((6, 3, 3), bool); occ[1:5, 1, 1] = True
    >>> seed = np.ravel_multi_index((1, 1, 1), occ.shape)
    >>> paths = shortest_optical_paths(occ, np.ones((6, 3, 3, 1)), 1.0, np.array([seed]), np.array([0.0]))
    >>> [int(np.unravel_index(v, occ.shape)[0]) for v in trace_path(paths, np.ravel_multi_index((4, 1, 1), occ.shape))]
    [4, 3, 2, 1]
    """
    n_channels = paths.depth_by_channel.shape[0]
    if not 0 <= channel < n_channels:
        raise SSSInputError(f"Channel {channel} does not exist; there are {n_channels}.")
    pred = paths.predecessor_by_channel[channel].reshape(-1)
    depth = paths.depth_by_channel[channel].reshape(-1)
    if not 0 <= voxel < len(pred):
        raise SSSInputError(f"Voxel {voxel} is outside the grid.")
    if not np.isfinite(depth[voxel]):
        return np.zeros(0, dtype=np.int64)
    out = [int(voxel)]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
        if len(out) > len(pred):
            raise RuntimeError("The predecessor links form a cycle; the solve is corrupt.")
    return np.asarray(out, dtype=np.int64)
