"""The serial exact solvers of :mod:`sss_core.solver.paths` (numba): a bucket queue and a binary heap.

``solve_channels_serial`` runs the channels in parallel, one thread each. The
bucket queue here keeps one linked list per bucket in a shared pool, so it
handles any number of buckets (strong κ contrast); the heap handles κ = 0.
When the bucket ring is short, :mod:`sss_core.solver.buckets` is used
instead, with every thread on one channel.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.solver.crossing import crosses_empty
from sss_core.solver.seed_queue import due_seeds, first_bucket, next_bucket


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
    crossed_start: NDArray[np.int64],
    crossed_steps: NDArray[np.int64] | None,
    unobstructed: NDArray[np.uint8],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    delta: float,
    n_buckets: int,
    homogeneous: bool,
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
) -> None:
    """Dial-style bucket queue with width delta <= lightest edge; n_buckets is a power of two.

    state: 0 empty voxel, 1 open, 2 settled (changed in place). Edge k exists where the voxels
    ``crossed_steps[crossed_start[k]:crossed_start[k + 1]]`` from its start are occupied; from a
    voxel with ``unobstructed`` 1 every edge exists. With 6, 18 or 26 neighbours ``crossed_steps``
    is None and numba compiles the check away (a test left in the loop costs a tenth of the solve).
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
    due = np.empty(order.shape[0], dtype=np.int64)
    next_seed = 0
    n_seeds = order.shape[0]
    current = first_bucket(seed_depth, order, inv_delta)
    while next_seed < n_seeds or live > 0:
        current = next_bucket(current, live, seed_depth, order, next_seed, inv_delta)
        # Seeds whose value falls in this bucket join now, unless a neighbour already beat them.
        next_seed, n_due = due_seeds(seed_index, seed_depth, order, next_seed, current, inv_delta, dist, due)
        for j in range(n_due):
            s = due[j]
            if state[s] == 1 and pred[s] == -1:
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
            check = False
            if crossed_steps is not None:
                check = unobstructed[p] == 0
            for k in range(steps.shape[0]):
                if crossed_steps is not None:
                    if check and crosses_empty(state, p, k, crossed_start, crossed_steps, 0):
                        continue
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
    crossed_start: NDArray[np.int64],
    crossed_steps: NDArray[np.int64] | None,
    unobstructed: NDArray[np.uint8],
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
) -> None:
    """Dijkstra with a binary heap and lazy deletion (any κ >= 0); ``crossed_steps`` as in ``_solve_buckets``."""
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
        check = False
        if crossed_steps is not None:
            check = unobstructed[p] == 0
        for k in range(steps.shape[0]):
            if crossed_steps is not None:
                if check and crosses_empty(state, p, k, crossed_start, crossed_steps, 0):
                    continue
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
def solve_channels_serial(
    occupancy: NDArray[np.uint8],
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64],
    lengths: NDArray[np.float64],
    crossed_start: NDArray[np.int64],
    crossed_steps: NDArray[np.int64] | None,
    unobstructed: NDArray[np.uint8],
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
            _solve_buckets(state, kappa[c], steps, lengths, crossed_start, crossed_steps, unobstructed, seed_index,
                           seed_depth[c], deltas[c], n_buckets[c], homogeneous, dist[c], pred[c])
        else:
            _solve_heap(state, kappa[c], steps, lengths, crossed_start, crossed_steps, unobstructed, seed_index,
                        seed_depth[c], dist[c], pred[c])
