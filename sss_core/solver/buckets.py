"""The exact bucket solver split over the cores: slabs of the grid solved side by side (numba).

The algorithm inside each piece is the bucket queue of :mod:`sss_core.solver.paths`:
bucket width Δ just below the lightest edge, so every node in the lowest
non-empty bucket is final and a whole bucket is settled at once. Each bucket
is a flat array in a short ring (``n_buckets`` of them, four for a
homogeneous medium), emptied as it is settled, and a node lowered within the
bucket it already waits in is not queued again.

Work split
    The grid is cut into T slabs across one axis, with equal numbers of
    occupied voxels. The axis is chosen per solve as the one that shares the
    seeds out most evenly, so that every slab has light of its own (for a
    light along x the cut runs along y or z). Each (channel, slab) pair is
    one task; T worker threads run them with the GIL released. Empty voxels
    belong to no slab: they keep +inf throughout, and an edge into one is
    dropped where an edge into another slab would become a message (only at
    the object's surface), so only the occupied voxels are reset per solve.
Phases
    A task solves its slab exactly from the seeds it holds, reading but never
    writing the other slabs. An edge into another slab that would lower its
    value becomes a message (voxel, value, predecessor). Between phases the
    messages are applied; every voxel they lower becomes a seed of the next
    phase in its slab, which corrects only what that light improves. When no
    message lowers anything, every slab holds the exact shortest paths of the
    whole graph: a light path crosses the cut once per phase, and real ones
    cross it once or twice. Reading a value another thread is writing is
    harmless, since a stale value is only ever larger: it can let a useless
    message through, never stop a useful one.

A phase waits for its slowest task only a few times per solve, so a busy core
(the window drawing, another program) delays the solve by a task's length at
most, never once per bucket.

The result equals the serial solvers' (and scipy's) to rounding; ties between
equally short paths may pick another predecessor.
"""

from __future__ import annotations

import threading
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.solver.crossing import Edges, crosses_empty
from sss_core.solver.edge_masks import CHUNK, full_chunk, improving_edges, lowest_bit
from sss_core.solver.seed_queue import due_seeds, first_bucket, next_bucket
from sss_core.solver.threads import worker_pool

#: Rings longer than this (a κ contrast above about 145 with 26 neighbours) are left to the serial solver: the
#: slabs size their rows for the worst case of a bucket before settling it, which a long ring multiplies.
MAX_RING_BUCKETS = 256
#: Each phase's marks are two values of a uint8 per voxel; past this many phases the solve starts over serially.
MAX_PHASES = 120


class SlabsUnsettled(RuntimeError):
    """The slabs did not settle within :data:`MAX_PHASES` phases (the caller solves again in one slab)."""


@numba.njit(cache=True, nogil=True)
def grow_ring(ring: NDArray[np.int32], count: NDArray[np.int64], cap: int | np.int64,
              new_cap: int | np.int64) -> NDArray[np.int32]:
    """The ring with rows of ``new_cap`` entries, each row's ``count`` entries kept."""
    out = np.empty(count.shape[0] * new_cap, dtype=np.int32)
    for b in range(count.shape[0]):
        out[b * new_cap:b * new_cap + count[b]] = ring[b * cap:b * cap + count[b]]
    return out


@numba.njit(cache=True, nogil=True)
def _grow_messages(node: NDArray[np.int64], value: NDArray[np.float64], pred: NDArray[np.int64], used: int,
                   new_cap: int) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    grown_node = np.empty(new_cap, dtype=np.int64)
    grown_value = np.empty(new_cap)
    grown_pred = np.empty(new_cap, dtype=np.int64)
    grown_node[:used] = node[:used]
    grown_value[:used] = value[:used]
    grown_pred[:used] = pred[:used]
    return grown_node, grown_value, grown_pred


class Messages(NamedTuple):
    """What a slab writes for the other slabs: per message the voxel, its lowered value and its predecessor."""

    node: NDArray[np.int64]
    value: NDArray[np.float64]
    pred: NDArray[np.int64]


#: The owner of an empty voxel: no slab, so an edge into it is dropped where it would become a message.
EMPTY = 255


@numba.njit(cache=True, nogil=True)
def initialise_range(start: int, stop: int, dist: NDArray[np.float64], pred: NDArray[np.int32]) -> None:
    """Voxels start:stop not reached, with no predecessor (the answer for empty voxels, kept there)."""
    for i in range(start, stop):
        dist[i] = np.inf
        pred[i] = -1


@numba.njit(cache=True, nogil=True)
def initialise_occupied(occupied: NDArray[np.int64], dist: NDArray[np.float64], pred: NDArray[np.int32],
                        state: NDArray[np.uint8]) -> None:
    """The given occupied voxels not reached yet, with no predecessor and no mark."""
    for j in range(occupied.shape[0]):
        i = np.uint64(occupied[j])
        dist[i] = np.inf
        pred[i] = -1
        state[i] = 0


@numba.njit(cache=True, nogil=True)
def initialise_values(occupied: NDArray[np.int64], dist: NDArray[np.float64], pred: NDArray[np.int32]) -> None:
    """:func:`initialise_occupied` for a state array made ready otherwise (a copy of a template)."""
    for j in range(occupied.shape[0]):
        i = np.uint64(occupied[j])
        dist[i] = np.inf
        pred[i] = -1


@numba.njit(cache=True, nogil=True)
def _settle_bucket(
    ring: NDArray[np.int32], base: int | np.integer[Any], waiting: int, me: int, owner: NDArray[np.uint8], current: np.int64,
    inv_delta: float, mask: np.int64, queued: np.uint8, settled: np.uint8, dist: NDArray[np.float64],
    pred: NDArray[np.int32], state: NDArray[np.uint8], kappa: NDArray[np.float64] | None, edges: Edges,
    crossed_steps: NDArray[np.int64] | None, count: NDArray[np.int64], cap: int, messages: Messages, n_msg: int,
) -> tuple[int, int]:
    """Settle the ``waiting`` entries of one bucket and relax their edges; returns (entries queued, messages written).

    Relaxing never queues into the bucket being settled (the ring holds more
    buckets than one edge can span), so its entries are read in place.
    Indices are unsigned, as in :func:`~sss_core.solver.channels.settle_channel`,
    so numba reads and writes without a wrap-around test.
    """
    added = 0
    steps, lengths, weights, crossed_start, unobstructed = edges
    msg_node, msg_value, msg_pred = messages
    nsteps = steps.shape[0]
    for e in range(waiting):
        p = np.int64(ring[np.uint64(base + e)])
        pu = np.uint64(p)
        if state[pu] == settled:
            continue  # a stale entry: the node was settled from a lower bucket
        state[pu] = settled
        d = dist[pu]
        kp = 0.0 if kappa is None else kappa[pu]
        # A long edge exists only over occupied voxels (any slab's), checked before its far end is read, which
        # then lies inside the padded grid; deep inside every edge exists. With 6, 18 or 26 neighbours
        # crossed_steps is None and numba compiles the check away (a test left in the loop cost a tenth of the solve).
        check = False
        if crossed_steps is not None:
            check = unobstructed[pu] == 0
        for first in range(0, nsteps, CHUNK):
            stop = min(first + CHUNK, nsteps)
            # The edges that would lower their far end, tested without branches (edge_masks); all of them where a
            # long edge may cross an empty voxel.
            todo = full_chunk(first, stop) if check else improving_edges(p, d, kp, first, stop, dist, kappa, edges)
            while todo:
                ku = np.uint64(first) + lowest_bit(todo)
                todo &= todo - np.uint64(1)
                if crossed_steps is not None:
                    if check and crosses_empty(owner, p, np.int64(ku), crossed_start, crossed_steps, EMPTY):
                        continue
                q = np.uint64(p + steps[ku])
                if kappa is None:
                    nd = d + weights[ku]
                else:
                    nd = d + lengths[ku] * (kp + kappa[q]) * 0.5
                # No state check: settled voxels hold their final value, so the test rejects them; an empty voxel
                # (+inf) passes, but only at the object's surface, and its owner (EMPTY) drops it below. Only an
                # edge of a voxel with ``check`` set comes here untested (the others' tests made the mask).
                old = dist[q]
                if check and not nd < old:
                    continue
                o = owner[q]
                if o != me:
                    if o == EMPTY:
                        continue
                    msg_node[n_msg] = np.int64(q)
                    msg_value[n_msg] = nd
                    msg_pred[n_msg] = p
                    n_msg += 1
                    continue
                b = np.int64(nd * inv_delta)
                if b <= current:
                    b = current + 1  # rounding can put a value a hair below the next bucket
                dist[q] = nd
                pred[q] = p
                if state[q] == queued:
                    # q waits in the bucket of its old value already: queue it again only if that changed.
                    old_bucket = np.int64(old * inv_delta)
                    if old_bucket <= current:
                        old_bucket = current + 1
                    if old_bucket == b:
                        continue
                state[q] = queued
                slot = np.uint64(b & mask)
                ring[np.uint64(np.int64(slot) * cap + count[slot])] = q
                count[slot] += 1
                added += 1
    return added, n_msg


@numba.njit(cache=True, nogil=True)
def solve_slab(
    me: int, owner: NDArray[np.uint8], phase: int, dist: NDArray[np.float64], pred: NDArray[np.int32],
    state: NDArray[np.uint8], kappa: NDArray[np.float64] | None, edges: Edges, crossed_steps: NDArray[np.int64] | None,
    seed_index: NDArray[np.int64], seed_depth: NDArray[np.float64], delta: float, n_buckets: int,
    ring: NDArray[np.int32], msg_node: NDArray[np.int64], msg_value: NDArray[np.float64], msg_pred: NDArray[np.int64],
) -> tuple[int, NDArray[np.int32], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """One phase of one slab: settle everything its seeds improve, and write the messages to other slabs.

    The seeds' values are already in ``dist`` (and their predecessors in
    ``pred``). ``state`` holds ``2 * phase - 1`` for a voxel queued in this
    phase and ``2 * phase`` for one settled in it, so nothing is reset
    between phases. ``ring`` and the three message arrays are
    scratch space kept between calls (fresh memory costs page faults, a
    tenth of a solve); they are grown when too small and returned, with the
    number of messages written at the start of the message arrays.
    """
    queued = np.uint8(2 * phase - 1)
    settled = np.uint8(2 * phase)
    inv_delta = 1.0 / delta
    mask = np.int64(n_buckets - 1)
    nsteps = edges.steps.shape[0]
    cap = max(1024, ring.shape[0] // n_buckets)
    if ring.shape[0] < n_buckets * cap:
        ring = np.empty(n_buckets * cap, dtype=np.int32)
    count = np.zeros(n_buckets, dtype=np.int64)
    live = 0
    msg_cap = msg_node.shape[0]
    n_msg = 0
    order = np.argsort(seed_depth)
    due = np.empty(order.shape[0], dtype=np.int64)
    next_seed = 0
    n_seeds = order.shape[0]
    current = first_bucket(seed_depth, order, inv_delta)
    while next_seed < n_seeds or live > 0:
        current = next_bucket(current, live, seed_depth, order, next_seed, inv_delta)
        slot = current & mask
        # Seeds whose value falls in this bucket join now, unless something already beat them.
        next_seed, n_due = due_seeds(seed_index, seed_depth, order, next_seed, current, inv_delta, dist, due)
        for j in range(n_due):
            s = due[j]
            if state[s] != settled:
                if count[slot] == cap:
                    ring = grow_ring(ring, count, cap, 2 * cap)
                    cap *= 2
                state[s] = queued
                ring[slot * cap + count[slot]] = s
                count[slot] += 1
                live += 1
        waiting = count[slot]
        # Room for the worst case before relaxing, so no array is reallocated inside the hot loop.
        need = int(count.max()) + waiting * nsteps
        if need > cap:
            new_cap = cap
            while new_cap < need:
                new_cap *= 2
            ring = grow_ring(ring, count, cap, new_cap)
            cap = new_cap
        if n_msg + waiting * nsteps > msg_cap:
            while msg_cap < n_msg + waiting * nsteps:
                msg_cap = max(2 * msg_cap, 4096)
            msg_node, msg_value, msg_pred = _grow_messages(msg_node, msg_value, msg_pred, n_msg, msg_cap)
        added, n_msg = _settle_bucket(ring, slot * cap, waiting, me, owner, current, inv_delta, mask, queued, settled,
                                      dist, pred, state, kappa, edges, crossed_steps, count, cap,
                                      Messages(msg_node, msg_value, msg_pred), n_msg)
        count[slot] = 0
        added -= waiting
        live += added
        current += 1
    return n_msg, ring, msg_node, msg_value, msg_pred


@numba.njit(cache=True, nogil=True)
def apply_messages(
    msg_node: NDArray[np.int64], msg_value: NDArray[np.float64], msg_pred: NDArray[np.int64],
    dist: NDArray[np.float64], pred: NDArray[np.int32], flag: NDArray[np.uint8],
) -> NDArray[np.int64]:
    """Lower every voxel a message improves; return those voxels, each once (``flag`` is left all zero)."""
    lowered = np.empty(msg_node.shape[0], dtype=np.int64)
    n = 0
    for e in range(msg_node.shape[0]):
        q = msg_node[e]
        if msg_value[e] < dist[q]:
            dist[q] = msg_value[e]
            pred[q] = msg_pred[e]
            if flag[q] == 0:
                flag[q] = 1
                lowered[n] = q
                n += 1
    for e in range(n):
        flag[lowered[e]] = 0
    return lowered[:n]


def slab_owner(occupancy: NDArray[np.bool_], axis: int, n_slabs: int) -> NDArray[np.uint8]:
    """Slabs across ``axis`` holding equal numbers of occupied voxels, as a flat C-order owner per voxel.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.buckets import slab_owner
    >>> occupancy = np.zeros((6, 3, 3), bool); occupancy[1:5, 1, 1] = True
    >>> slab_owner(occupancy, 0, 2).reshape(6, 3, 3)[:, 1, 1].tolist()
    [255, 0, 0, 1, 1, 255]

    Empty voxels belong to no slab (:data:`EMPTY`).
    """
    return owner_from_layers(layer_owner(occupancy, axis, n_slabs), occupancy, axis)


def layer_owner(occupancy: NDArray[np.bool_], axis: int, n_slabs: int) -> NDArray[np.uint8]:
    """The slab of each grid layer across ``axis``, so that the slabs hold equal numbers of occupied voxels."""
    other = tuple(a for a in range(3) if a != axis)
    per_layer = np.count_nonzero(occupancy, axis=other)
    cumulative = np.cumsum(per_layer)
    total = max(int(cumulative[-1]), 1)
    return np.minimum((cumulative - per_layer / 2) * n_slabs // total, n_slabs - 1).astype(np.uint8)


def owner_from_layers(layers: NDArray[np.uint8], occupancy: NDArray[np.bool_], axis: int) -> NDArray[np.uint8]:
    """The flat C-order slab of every occupied voxel from the slab of each layer across ``axis``; EMPTY elsewhere."""
    layer_shape = [1, 1, 1]
    layer_shape[axis] = occupancy.shape[axis]
    return np.where(occupancy, layers.reshape(layer_shape), np.uint8(EMPTY)).astype(np.uint8).reshape(-1)


def best_split_axis(shape: tuple[int, int, int], layers: list[NDArray[np.uint8]], seed_index: NDArray[np.int64],
                    n_slabs: int) -> int:
    """The axis whose slabs share the seeds out most evenly (the smallest slab's share is largest).

    ``layers[axis]`` is :func:`layer_owner` across that axis.
    """
    coordinates = np.unravel_index(seed_index, shape)
    best_axis, best_share = 0, -1.0
    for axis, layer in enumerate(layers):
        share = np.bincount(layer[coordinates[axis]], minlength=n_slabs).min() / max(len(seed_index), 1)
        if share > best_share:
            best_axis, best_share = axis, share
    return best_axis


_SCRATCH = threading.local()


def _scratch(name: str, dtype: type, size: int = 4096) -> NDArray[Any]:
    """This thread's scratch array ``name`` (made on first use, then whatever size it grew to)."""
    array: NDArray[Any] | None = getattr(_SCRATCH, name, None)
    if array is None:
        array = np.empty(size, dtype=dtype)
        setattr(_SCRATCH, name, array)
    return array


def _solve_slab_with_scratch(*task: Any) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """:func:`solve_slab` with the calling worker thread's scratch arrays; returns copies of its messages."""
    n_msg, ring, node, value, came_from = solve_slab(  # type: ignore[call-arg]
        *task, _scratch("ring", np.int32), _scratch("node", np.int64), _scratch("value", np.float64),
        _scratch("came_from", np.int64),
    )
    _SCRATCH.ring, _SCRATCH.node, _SCRATCH.value, _SCRATCH.came_from = ring, node, value, came_from
    return node[:n_msg].copy(), value[:n_msg].copy(), came_from[:n_msg].copy()


def solve_slabs(
    occupied: NDArray[np.int64], owner: NDArray[np.uint8], n_slabs: int, kappa: NDArray[np.float64],
    steps: NDArray[np.int64], lengths: NDArray[np.float64], seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64], deltas: NDArray[np.float64], n_buckets: NDArray[np.int64],
    uniform_kappa: NDArray[np.float64] | None, dist: NDArray[np.float64], pred: NDArray[np.int32], *, n_workers: int,
    empty_ready: bool = False,
    crossing: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]] | None = None,
    init_in_caller: bool = False,
) -> int:
    """Solve every channel over ``n_slabs`` slabs (see the module doc); returns the number of phases.

    ``occupied`` lists the occupied voxels (flat indices), ``owner`` gives
    every voxel's slab (:data:`EMPTY` for empty ones, as :func:`slab_owner`
    makes it). ``kappa`` is ``(C, n)``, ``seed_depth`` ``(C, k)``; ``dist``
    and ``pred`` ``(C, n)`` are filled completely, except that with
    ``empty_ready`` the empty voxels are taken to hold +inf and -1 already
    (arrays of an earlier solve on the same grid: the solver never writes
    there). For a homogeneous medium give its κ per channel as
    ``uniform_kappa``; ``kappa`` is then never read and may be ``(C, 0)``.
    ``crossing`` is ``(start, steps, unobstructed)``: the voxels each edge
    crosses as linear steps, in the CSR form of
    :func:`~sss_core.solver.graph.edge_clearance`, and the voxels from which none
    can be empty (:func:`~sss_core.solver.paths.unobstructed_voxels`), as
    :attr:`~sss_core.solver.paths.Medium.crossing` holds them for the stencils 98
    and 290; by default none (6, 18, 26).
    Raises :class:`SlabsUnsettled` past :data:`MAX_PHASES` (the caller then
    solves in one slab: :func:`~sss_core.solver.choice.after_unsettled_split`). With ``init_in_caller`` the arrays are made ready in the
    calling thread rather than on the pool, for a caller whose pool threads
    are still busy with other work: the first phase's tasks then queue
    behind that work and start as its threads come free.
    """
    if crossing is None:
        crossing = (np.zeros(len(steps) + 1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, np.uint8))
    crossed_start, crossed_steps, unobstructed = crossing
    # None for the stencils whose edges cross no voxel: the kernels are then compiled without the check.
    crossed_steps_or_none = crossed_steps if len(crossed_steps) else None
    n_channels = kappa.shape[0]
    homogeneous = uniform_kappa is not None
    weights = np.zeros((n_channels, len(steps))) if uniform_kappa is None else uniform_kappa[:, None] * lengths[None, :]
    edges = [Edges(steps, lengths, weights[c], crossed_start, unobstructed) for c in range(n_channels)]
    # Per calling thread, so two solves at once (the window and a comparison) never share it.
    state = _scratch("state", np.uint8, 0)
    if state.shape[0] < dist.size:
        state = _SCRATCH.state = np.empty(dist.size, dtype=np.uint8)
    state = state[:dist.size].reshape(n_channels, -1)
    pool = worker_pool(n_workers)

    def run_all(function, tasks):  # type: ignore[no-untyped-def]
        if n_workers == 1 or len(tasks) == 1:
            return [function(*task) for task in tasks]
        return list(pool.map(lambda task: function(*task), tasks))

    size = dist.shape[1]
    if init_in_caller:
        for c in range(n_channels):
            if not empty_ready:
                initialise_range(0, size, dist[c], pred[c])
            initialise_occupied(occupied, dist[c], pred[c], state[c])
    else:
        if not empty_ready:
            bounds = np.linspace(0, size, n_workers + 1).astype(np.int64)
            run_all(initialise_range, [(int(bounds[w]), int(bounds[w + 1]), dist[c], pred[c])
                                       for c in range(n_channels) for w in range(n_workers)])
        run_all(initialise_occupied, [(part, dist[c], pred[c], state[c])
                                      for c in range(n_channels) for part in np.array_split(occupied, n_workers)])
    seed_owner = owner[seed_index]
    seeds: dict[tuple[int, int], tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for c in range(n_channels):
        # Duplicate seed voxels keep their smallest value, as from the virtual super-source.
        np.minimum.at(dist[c], seed_index, seed_depth[c])
        for s in range(n_slabs):
            mine = seed_owner == s
            if mine.any():
                seeds[(c, s)] = (seed_index[mine], seed_depth[c][mine])
    flag = np.zeros(size, dtype=np.uint8)
    phase = 0
    while seeds:
        phase += 1
        if phase > MAX_PHASES:
            raise SlabsUnsettled("the slab solver did not settle within its phase limit")
        keys = list(seeds)
        # κ is None for a homogeneous medium, so the kernels are compiled without the per-edge κ test.
        tasks = [(s, owner, phase, dist[c], pred[c], state[c], None if homogeneous else kappa[c], edges[c],
                  crossed_steps_or_none, seeds[(c, s)][0], seeds[(c, s)][1], float(deltas[c]), int(n_buckets[c]))
                 for c, s in keys]
        results = run_all(_solve_slab_with_scratch, tasks)
        seeds = {}
        for c in range(n_channels):
            messages = [results[i] for i, key in enumerate(keys) if key[0] == c and len(results[i][0])]
            if not messages:
                continue
            node, value, came_from = (np.concatenate(parts) for parts in zip(*messages, strict=True))
            improved = apply_messages(node, value, came_from, dist[c], pred[c], flag)
            for s in range(n_slabs):
                mine = improved[owner[improved] == s]
                if len(mine):
                    seeds[(c, s)] = (mine.astype(np.int64), dist[c][mine])
    return phase
