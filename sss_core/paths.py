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
    """Solver output.

    Parameters
    ----------
    optical_depth : numpy.ndarray
        ``(nx, ny, nz, 3)`` float64 D per channel; inf where unreachable or empty.
    predecessor : numpy.ndarray
        ``(nx, ny, nz, 3)`` int64 linear index of the previous voxel on the path,
        -1 at seeds, empty voxels and unreachable ones.
    source_seed : numpy.ndarray
        ``(nx, ny, nz, 3)`` int64 linear index of the seed each path starts from, -1 where none.
    algorithm : str
        "buckets" or "heap" (per solve; the same for all channels).
    """

    optical_depth: NDArray[np.float64]
    predecessor: NDArray[np.int64]
    source_seed: NDArray[np.int64]
    algorithm: str


@numba.njit(cache=True, nogil=True)
def _settle_from(
    p: np.int64,
    d: np.float64,
    occupancy: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    dist: NDArray[np.float64],
    pred: NDArray[np.int64],
    root: NDArray[np.int64],
    settled: NDArray[np.uint8],
    out_nodes: NDArray[np.int64],
) -> int:
    """Relax the edges of settled node p; write improved neighbours to out_nodes, return their count."""
    count = 0
    kp = kappa[p]
    for k in range(steps.shape[0]):
        q = p + steps[k]
        if occupancy[q] == 0 or settled[q] != 0:
            continue
        nd = d + lengths[k] * (kp + kappa[q]) * 0.5
        if nd < dist[q]:
            dist[q] = nd
            pred[q] = p
            root[q] = root[p]
            out_nodes[count] = q
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _solve_buckets(
    occupancy: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    delta: float,
    n_buckets: int,
    dist: NDArray[np.float64],
    pred: NDArray[np.int64],
    root: NDArray[np.int64],
) -> None:
    n = occupancy.shape[0]
    settled = np.zeros(n, dtype=np.uint8)
    inv_delta = 1.0 / delta
    head = np.full(n_buckets, -1, dtype=np.int64)
    capacity = max(1024, 2 * seed_index.shape[0] + n // 4)
    entry_node = np.empty(capacity, dtype=np.int64)
    entry_next = np.empty(capacity, dtype=np.int64)
    free = -1
    used = 0
    live = 0
    improved = np.empty(steps.shape[0], dtype=np.int64)

    order = np.argsort(seed_depth)
    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if seed_depth[i] < dist[s]:
            dist[s] = seed_depth[i]
            pred[s] = -1
            root[s] = s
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
        # Seeds whose value falls in this bucket join the queue now, unless a neighbour already beat them.
        while next_seed < n_seeds and np.int64(seed_depth[order[next_seed]] * inv_delta) <= current:
            s = seed_index[order[next_seed]]
            next_seed += 1
            if settled[s] == 0 and dist[s] == seed_depth[order[next_seed - 1]] and pred[s] == -1:
                slot = current % n_buckets
                if free >= 0:
                    e = free
                    free = entry_next[e]
                else:
                    if used == capacity:
                        capacity *= 2
                        grown_node = np.empty(capacity, dtype=np.int64)
                        grown_next = np.empty(capacity, dtype=np.int64)
                        grown_node[:used] = entry_node[:used]
                        grown_next[:used] = entry_next[:used]
                        entry_node = grown_node
                        entry_next = grown_next
                    e = used
                    used += 1
                entry_node[e] = s
                entry_next[e] = head[slot]
                head[slot] = e
                live += 1
        slot = current % n_buckets
        while head[slot] >= 0:
            e = head[slot]
            head[slot] = entry_next[e]
            entry_next[e] = free
            free = e
            live -= 1
            p = entry_node[e]
            if settled[p] != 0:
                continue
            d = dist[p]
            settled[p] = 1
            count = _settle_from(p, d, occupancy, kappa, steps, lengths, dist, pred, root, settled, improved)
            for j in range(count):
                q = improved[j]
                b = np.int64(dist[q] * inv_delta)
                if b <= current:
                    b = current + 1  # rounding can put a value a hair below the next bucket
                target = b % n_buckets
                if free >= 0:
                    e2 = free
                    free = entry_next[e2]
                else:
                    if used == capacity:
                        capacity *= 2
                        grown_node = np.empty(capacity, dtype=np.int64)
                        grown_next = np.empty(capacity, dtype=np.int64)
                        grown_node[:used] = entry_node[:used]
                        grown_next[:used] = entry_next[:used]
                        entry_node = grown_node
                        entry_next = grown_next
                    e2 = used
                    used += 1
                entry_node[e2] = q
                entry_next[e2] = head[target]
                head[target] = e2
                live += 1
        current += 1


@numba.njit(cache=True, nogil=True)
def _solve_heap(
    occupancy: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    dist: NDArray[np.float64],
    pred: NDArray[np.int64],
    root: NDArray[np.int64],
) -> None:
    n = occupancy.shape[0]
    settled = np.zeros(n, dtype=np.uint8)
    capacity = max(1024, seed_index.shape[0] + n // 4)
    heap_key = np.empty(capacity, dtype=np.float64)
    heap_node = np.empty(capacity, dtype=np.int64)
    size = 0
    improved = np.empty(steps.shape[0], dtype=np.int64)
    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if seed_depth[i] < dist[s]:
            dist[s] = seed_depth[i]
            pred[s] = -1
            root[s] = s
    for i in range(seed_index.shape[0]):
        s = seed_index[i]
        if dist[s] != seed_depth[i]:
            continue
        if size == capacity:
            capacity *= 2
            heap_key = np.concatenate((heap_key, np.empty(capacity - size)))
            heap_node = np.concatenate((heap_node, np.empty(capacity - size, dtype=np.int64)))
        # sift up
        c = size
        size += 1
        while c > 0:
            parent = (c - 1) >> 1
            if heap_key[parent] <= seed_depth[i]:
                break
            heap_key[c] = heap_key[parent]
            heap_node[c] = heap_node[parent]
            c = parent
        heap_key[c] = seed_depth[i]
        heap_node[c] = s
    while size > 0:
        d = heap_key[0]
        p = heap_node[0]
        size -= 1
        last_key = heap_key[size]
        last_node = heap_node[size]
        c = 0
        while True:
            child = 2 * c + 1
            if child >= size:
                break
            if child + 1 < size and heap_key[child + 1] < heap_key[child]:
                child += 1
            if heap_key[child] >= last_key:
                break
            heap_key[c] = heap_key[child]
            heap_node[c] = heap_node[child]
            c = child
        if size > 0:
            heap_key[c] = last_key
            heap_node[c] = last_node
        if settled[p] != 0 or d > dist[p]:
            continue
        settled[p] = 1
        count = _settle_from(p, d, occupancy, kappa, steps, lengths, dist, pred, root, settled, improved)
        for j in range(count):
            q = improved[j]
            key = dist[q]
            if size == capacity:
                capacity *= 2
                heap_key = np.concatenate((heap_key, np.empty(capacity - size)))
                heap_node = np.concatenate((heap_node, np.empty(capacity - size, dtype=np.int64)))
            c = size
            size += 1
            while c > 0:
                parent = (c - 1) >> 1
                if heap_key[parent] <= key:
                    break
                heap_key[c] = heap_key[parent]
                heap_node[c] = heap_node[parent]
                c = parent
            heap_key[c] = key
            heap_node[c] = q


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
    dist: NDArray[np.float64],
    pred: NDArray[np.int64],
    root: NDArray[np.int64],
) -> None:
    for c in numba.prange(kappa.shape[0]):
        if deltas[c] > 0:
            _solve_buckets(occupancy, kappa[c], steps, lengths, seed_index, seed_depth[c], deltas[c],
                           n_buckets[c], dist[c], pred[c], root[c])
        else:
            _solve_heap(occupancy, kappa[c], steps, lengths, seed_index, seed_depth[c], dist[c], pred[c], root[c])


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
    n_channels = kappa.shape[3]
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    seed_depth = np.asarray(seed_depth, dtype=np.float64)
    if seed_depth.ndim == 1:
        seed_depth = np.repeat(seed_depth[:, None], n_channels, axis=1)
    if seed_depth.shape != (len(seed_index), n_channels):
        raise SSSInputError(f"seed_depth must be (k,) or (k, {n_channels}); got {seed_depth.shape}.")
    if len(seed_index) and (seed_index.min() < 0 or seed_index.max() >= occupancy.size):
        raise SSSInputError("A seed index lies outside the grid.")
    if len(seed_index) and not occupancy.reshape(-1)[seed_index].all():
        raise SSSInputError("A seed lies in an empty voxel; seeds must be occupied voxels.")
    if not np.all(np.isfinite(seed_depth)):
        raise SSSInputError("Seed depths must be finite; a seed with no light should be left out.")

    offsets = stencil(neighbourhood)
    steps = linear_offsets(occupancy.shape, offsets)
    lengths = voxel_size * np.linalg.norm(offsets, axis=1)
    occ_flat = np.ascontiguousarray(occupancy.reshape(-1), dtype=np.uint8)
    kappa_cf = np.ascontiguousarray(np.moveaxis(kappa.reshape(-1, n_channels), 1, 0))
    deltas = np.zeros(n_channels)
    n_buckets = np.zeros(n_channels, dtype=np.int64)
    used = "heap"
    if algorithm not in ("auto", "buckets", "heap"):
        raise SSSInputError(f"Unknown solver algorithm '{algorithm}'; use auto, buckets or heap.")
    if algorithm != "heap" and occ_flat.any():
        inside = kappa_cf[:, occ_flat.astype(bool)]
        k_min, k_max = inside.min(axis=1), inside.max(axis=1)
        lightest = lengths.min() * k_min
        heaviest = lengths.max() * k_max
        with np.errstate(divide="ignore"):
            spans = np.where(lightest > 0, heaviest / np.where(lightest > 0, lightest, 1.0), np.inf)
        fits = (lightest > 0) & (spans + 2 < MAX_BUCKETS)
        if fits.all() or algorithm == "buckets":
            if not fits.all():
                raise SSSInputError("The bucket solver needs every κ > 0 and a moderate κ contrast; use 'heap'.")
            deltas = lightest * (1.0 - 1e-9)
            n_buckets = (np.floor(heaviest / deltas) + 3).astype(np.int64)
            used = "buckets"
    dist = np.full((n_channels, occ_flat.size), np.inf)
    pred = np.full((n_channels, occ_flat.size), -1, dtype=np.int64)
    root = np.full((n_channels, occ_flat.size), -1, dtype=np.int64)
    depth_cf = np.ascontiguousarray(seed_depth.T)
    _solve_channels(occ_flat, kappa_cf, steps, lengths, seed_index, depth_cf, deltas, n_buckets, dist, pred, root)
    shape = (*occupancy.shape, n_channels)
    return OpticalPaths(
        np.moveaxis(dist, 0, 1).reshape(shape),
        np.moveaxis(pred, 0, 1).reshape(shape),
        np.moveaxis(root, 0, 1).reshape(shape),
        used,
    )


def trace_path(paths: OpticalPaths, voxel: int, *, channel: int = 0) -> NDArray[np.int64]:
    """Linear indices of the voxels on the light path from ``voxel`` back to its seed.

    The first element is ``voxel``, the last the seed. Empty when the voxel is
    unreachable or empty.
    """
    pred = paths.predecessor.reshape(-1, paths.predecessor.shape[-1])[:, channel]
    depth = paths.optical_depth.reshape(-1, paths.optical_depth.shape[-1])[:, channel]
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
