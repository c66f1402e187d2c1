"""The exact bucket solver on one whole channel (numba), and how the channels share the cores.

A channel that has a core to itself needs no cut and no messages: this
kernel is the bucket queue of :mod:`sss_core.solver.buckets` over the
whole grid, leaner for it. Its ``state`` array marks every empty voxel with
:data:`EMPTY` once per grid (:func:`channel_state`), so the one byte read when
an edge would lower a value says both "empty: drop the edge" and "already
queued", where the slab solver reads an owner and a state (about a quarter of
the slab kernel's time on the bunny at resolution 128, measured with one
thread).

How the channels share the cores (:func:`solve_all_channels`)
    With C channels and W worker threads, the first ``C - C % W`` channels
    run whole, one per thread at a time; each of the ``C % W`` left over is
    split into W slabs (:func:`~sss_core.solver.buckets.solve_slabs`) once
    the whole ones are done, so no core idles while another finishes a
    channel. Three channels on two cores: two whole, then the third in
    halves, 1.5 channel-times instead of the 2 of one thread per channel.
    A small grid (below :data:`~sss_core.solver.choice.SPLIT_MIN_VOXELS`
    occupied voxels), where a cut's phases cost more than they save, runs
    every channel whole. How many are split is the caller's
    :class:`~sss_core.solver.choice.Choice` (``split_channels``).

The results equal the slab solver's and scipy's to rounding; ties between
equally short paths may pick another predecessor.
"""

from __future__ import annotations

from concurrent.futures import Future

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.solver.buckets import grow_ring, initialise_values, solve_slabs
from sss_core.solver.crossing import Edges, crosses_empty
from sss_core.solver.edge_masks import CHUNK, full_chunk, improving_edges, lowest_bit
from sss_core.solver.seed_queue import due_seeds, first_bucket, next_bucket
from sss_core.solver.threads import worker_pool

#: The state of an empty voxel: the kernel drops any edge into it (and never reads its distance as a value).
EMPTY = np.uint8(255)
_QUEUED = np.uint8(1)
_SETTLED = np.uint8(2)


def channel_state(occupancy: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A state array for :func:`settle_channel`: 0 at occupied voxels, :data:`EMPTY` elsewhere (flat).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.channels import channel_state
    >>> channel_state(np.array([0, 1, 1, 0], np.uint8)).tolist()
    [255, 0, 0, 255]
    """
    return np.where(np.asarray(occupancy, dtype=bool).reshape(-1), np.uint8(0), EMPTY).astype(np.uint8)


def empty_shell(occupancy: NDArray[np.bool_], reach: int) -> NDArray[np.int64]:
    """Flat indices of the empty voxels within ``reach`` voxels (per axis) of an occupied one.

    Every empty voxel an edge of a stencil of that reach can end in is among
    them. The solvers hold −inf there while they run, so the one comparison
    ``nd < dist[q]`` already drops an edge out of the object, with no further
    test (+inf there, as the result has it, passes it and needs one).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.channels import empty_shell
    >>> occupancy = np.zeros((5, 5, 5), bool); occupancy[2, 2, 2] = True
    >>> len(empty_shell(occupancy, 1)), len(empty_shell(occupancy, 2))
    (26, 124)
    """
    occupied = np.asarray(occupancy, dtype=bool)
    mask = occupied.copy()
    # A cube is three one-axis dilations; each is a few in-place ORs of shifted slices (numpy, no per-voxel loop).
    for axis in range(3):
        grown = mask.copy()
        for shift in range(1, reach + 1):
            ahead = [slice(None)] * 3
            behind = [slice(None)] * 3
            ahead[axis], behind[axis] = slice(shift, None), slice(None, -shift)
            grown[tuple(behind)] |= mask[tuple(ahead)]
            grown[tuple(ahead)] |= mask[tuple(behind)]
        mask = grown
    mask &= ~occupied
    return np.flatnonzero(mask)


#: The rows of a ring start with room for the occupied voxels over this many buckets (four: a homogeneous
#: medium's ring, whose rows never grow), and at least :data:`MIN_RING_ROW` entries.
RING_ROWS_FOR = 4
MIN_RING_ROW = 4096
#: A bucket is settled in blocks of at least this many voxels where its rows may overflow: fewer make the rows grow.
MIN_BLOCK = 64


def ring_rows(n_occupied: int, n_buckets: int) -> int:
    """Entries per row a ring of ``n_buckets`` starts with: all occupied voxels for a short ring, a share for a long one.

    Examples
    --------
    >>> from sss_core.solver.channels import ring_rows
    >>> ring_rows(400_000, 4), ring_rows(400_000, 32), ring_rows(100, 32)
    (400000, 50000, 100)
    """
    full = max(n_occupied, 1)
    share = max(full * RING_ROWS_FOR // max(n_buckets, 1), MIN_RING_ROW)
    return min(full, share)


@numba.njit(cache=True, nogil=True, inline="always")
def _relax_marked(todo: np.uint64, first: int | np.int64, p: np.int64, d: float, kp: float, check: bool,
                  current: np.int64, inv_delta: float, mask: np.int64, cap: np.int64, dist: NDArray[np.float64],
                  pred: NDArray[np.int32], state: NDArray[np.uint8], kappa: NDArray[np.float64] | None, edges: Edges,
                  crossed_steps: NDArray[np.int64] | None, ring: NDArray[np.int32], count: NDArray[np.int64]) -> int:
    """Relax the edges ``first + b`` for each set bit b of ``todo`` out of the voxel p being settled (value d);
    returns the entries queued.

    Every index is unsigned: numba then indexes without the test and fix for
    a negative (wrap-around) index, which cost about a tenth of the kernel's
    time (measured on the bunny at resolution 128, one thread). The body is
    written here, in the loop, not in a function of its own: inlined with its
    early returns, such a function made the kernel 5× slower with 98
    neighbours (the slab kernel's twin, 2×).
    """
    added = 0
    steps, lengths, weights, crossed_start, _ = edges
    while todo:
        ku = np.uint64(first) + lowest_bit(todo)
        todo &= todo - np.uint64(1)
        if crossed_steps is not None:
            if check and crosses_empty(state, p, np.int64(ku), crossed_start, crossed_steps, EMPTY):
                continue
        q = np.uint64(p + steps[ku])
        if kappa is None:
            nd = d + weights[ku]
        else:
            nd = d + lengths[ku] * (kp + kappa[q]) * 0.5
        old = dist[q]
        # Settled voxels hold their final value, which rejects nd; the empty shell holds -inf and rejects it too.
        # Only an edge of a voxel with ``check`` set comes here untested: the others' tests made the mask.
        if check and not nd < old:
            continue
        sq = state[q]
        if sq == EMPTY:
            continue
        b = np.int64(nd * inv_delta)
        if b <= current:
            b = current + 1  # rounding can put a value a hair below the next bucket
        dist[q] = nd
        pred[q] = p
        state[q] = _QUEUED
        if sq == _QUEUED:
            old_bucket = np.int64(old * inv_delta)
            if old_bucket <= current:
                old_bucket = current + 1
            if old_bucket == b:
                continue  # already waiting in the bucket of its new value
        sl = np.uint64(b & mask)
        ring[np.uint64(np.int64(sl) * cap + count[sl])] = q
        count[sl] += 1
        added += 1
    return added


@numba.njit(cache=True, nogil=True)
def _settle_entries(
    ring: NDArray[np.int32], base: np.int64, first_entry: int | np.int64, stop_entry: int | np.int64,
    current: np.int64, inv_delta: float, mask: np.int64, cap: np.int64, dist: NDArray[np.float64],
    pred: NDArray[np.int32], state: NDArray[np.uint8], kappa: NDArray[np.float64] | None, edges: Edges,
    crossed_steps: NDArray[np.int64] | None, count: NDArray[np.int64],
) -> int:
    """Settle the bucket's entries [first_entry, stop_entry) and relax their edges; returns the entries queued.

    The rows must have room for every edge of these entries: this loop never
    grows the ring, so numba keeps the ring and its row length in registers
    (a test and a possible growth per voxel inside it cost a sixth of the
    kernel on the bunny at resolution 128).
    """
    nsteps = edges.steps.shape[0]
    unobstructed = edges.unobstructed
    added = 0
    for e in range(first_entry, stop_entry):
        p = np.int64(ring[np.uint64(base + e)])
        pu = np.uint64(p)
        if state[pu] == _SETTLED:
            continue  # a stale entry: settled from a lower bucket
        state[pu] = _SETTLED
        d = dist[pu]
        kp = 0.0 if kappa is None else kappa[pu]
        check = False
        if crossed_steps is not None:
            check = unobstructed[pu] == 0
        if nsteps <= CHUNK and not check:  # 6, 18 and 26 neighbours: one mask, no chunk loop (a tenth of the kernel)
            added += _relax_marked(improving_edges(p, d, kp, 0, nsteps, dist, kappa, edges), 0, p, d, kp, check,
                                   current, inv_delta, mask, cap, dist, pred, state, kappa, edges, crossed_steps,
                                   ring, count)
            continue
        for first in range(0, nsteps, CHUNK):
            stop = min(first + CHUNK, nsteps)
            # The edges worth relaxing, tested without branches (edge_masks); all of them where a long edge
            # may cross an empty voxel, each then tested for that before its far end is read.
            todo = full_chunk(first, stop) if check else improving_edges(p, d, kp, first, stop, dist, kappa, edges)
            added += _relax_marked(todo, first, p, d, kp, check, current, inv_delta, mask, cap, dist, pred, state,
                                   kappa, edges, crossed_steps, ring, count)
    return added


@numba.njit(cache=True, nogil=True)
def settle_channel(
    dist: NDArray[np.float64], pred: NDArray[np.int32], state: NDArray[np.uint8], kappa: NDArray[np.float64] | None,
    edges: Edges, crossed_steps: NDArray[np.int64] | None, seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64], delta: float, n_buckets: int, n_occupied: int, row: int,
) -> None:
    """Shortest paths of one channel over the whole grid from seeds whose values are already in ``dist``.

    ``kappa`` is the channel's κ per voxel, or None for a homogeneous
    medium (its edge weights are then ``edges.weights``, and numba compiles the
    kernel without the κ test: a sixth of its time on the bunny).
    ``state`` is :func:`channel_state`'s array (occupied voxels 0, changed
    in place to queued and settled); the occupied voxels hold +inf and -1 in
    ``dist`` and ``pred`` except the seeds' values.

    The ring starts with rows of ``row`` entries (:func:`ring_rows`). A
    bucket is settled in blocks of entries that cannot overflow a row (each
    voxel queues at most one entry an edge); between blocks the rows double
    when the fullest has room for fewer than :data:`MIN_BLOCK` voxels' edges.
    A bucket never holds a voxel twice, so rows of ``n_occupied`` entries are
    never grown and their bucket is settled in one block. A strong κ contrast
    needs a long ring (32 buckets for marble veined with ketchup) whose rows
    hold only the light front's voxels, so it costs the memory of the front,
    not ``n_buckets × n_occupied``.
    """
    inv_delta = 1.0 / delta
    mask = np.int64(n_buckets - 1)
    nsteps = edges.steps.shape[0]
    full = np.int64(max(n_occupied, 1))
    cap = np.int64(max(row, 1))
    if cap > full:
        cap = full
    ring = np.empty(n_buckets * cap, dtype=np.int32)
    count = np.zeros(n_buckets, dtype=np.int64)
    live = 0
    order = np.argsort(seed_depth)
    due = np.empty(order.shape[0], dtype=np.int64)
    next_seed = 0
    n_seeds = order.shape[0]
    current = first_bucket(seed_depth, order, inv_delta)
    while next_seed < n_seeds or live > 0:
        current = next_bucket(current, live, seed_depth, order, next_seed, inv_delta)
        slot = current & mask
        base = slot * cap
        next_seed, n_due = due_seeds(seed_index, seed_depth, order, next_seed, current, inv_delta, dist, due)
        if count[slot] + n_due > cap:
            new_cap = cap
            while new_cap < count[slot] + n_due:
                new_cap *= 2
            if new_cap > full:
                new_cap = full
            ring, cap = grow_ring(ring, count, cap, new_cap), new_cap
            base = slot * cap
        for j in range(n_due):
            s = due[j]
            if state[s] == 0:  # not queued already (a duplicate voxel)
                state[s] = _QUEUED
                ring[base + count[slot]] = s
                count[slot] += 1
                live += 1
        waiting = count[slot]
        added = 0
        e = np.int64(0)
        while e < waiting:
            stop = waiting
            if cap < full:  # rows that may overflow: a block of voxels whose edges fit in the fullest row
                room = (cap - count.max()) // nsteps
                if room < MIN_BLOCK and room < waiting - e:
                    new_cap = min(max(2 * cap, count.max() + MIN_BLOCK * nsteps), full)
                    ring, cap = grow_ring(ring, count, cap, new_cap), new_cap
                    base = slot * cap
                    room = (cap - count.max()) // nsteps
                if cap < full:
                    stop = min(waiting, e + max(room, 1))
            added += _settle_entries(ring, base, e, stop, current, inv_delta, mask, cap, dist, pred, state, kappa,
                                     edges, crossed_steps, count)
            e = stop
        count[slot] = 0
        live += added - waiting
        current += 1


@numba.njit(cache=True, nogil=True)
def _prepare_channel(state_template: NDArray[np.uint8], state: NDArray[np.uint8], occupied: NDArray[np.int64],
                     shell: NDArray[np.int64], seed_index: NDArray[np.int64], seed_depth: NDArray[np.float64],
                     dist: NDArray[np.float64], pred: NDArray[np.int32]) -> None:
    """One pass before a channel's solve: the state template copied, the occupied voxels not reached, the shell
    at −inf and each seed voxel at its smallest value (duplicates keep the least, as from the super-source)."""
    state[:] = state_template
    initialise_values(occupied, dist, pred)  # (the template holds 0 at them already)
    _fill(dist, shell, -np.inf)
    for j in range(seed_index.shape[0]):
        s = seed_index[j]
        if seed_depth[j] < dist[s]:
            dist[s] = seed_depth[j]


@numba.njit(cache=True, nogil=True)
def _fill(values: NDArray[np.float64], where: NDArray[np.int64], value: float) -> None:
    for j in range(where.shape[0]):
        values[where[j]] = value


def _solve_whole(c: int, state_template: NDArray[np.uint8], occupied: NDArray[np.int64],
                 kappa: NDArray[np.float64] | None, steps: NDArray[np.int64], lengths: NDArray[np.float64],
                 weights: NDArray[np.float64], crossing: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]],
                 seed_index: NDArray[np.int64], seed_depth: NDArray[np.float64], deltas: NDArray[np.float64],
                 n_buckets: NDArray[np.int64], dist: NDArray[np.float64], pred: NDArray[np.int32],
                 shell: NDArray[np.int64]) -> None:
    """Channel ``c`` whole, in the calling thread (with its own state array); the shell is +inf again after."""
    state = np.empty_like(state_template)
    crossed_start, crossed_steps, unobstructed = crossing
    try:
        _prepare_channel(state_template, state, occupied, shell, seed_index, seed_depth[c], dist[c], pred[c])
        settle_channel(dist[c], pred[c], state, None if kappa is None else kappa[c],
                       Edges(steps, lengths, weights[c], crossed_start, unobstructed),
                       crossed_steps if len(crossed_steps) else None, seed_index, seed_depth[c], float(deltas[c]),
                       int(n_buckets[c]), len(occupied), ring_rows(len(occupied), int(n_buckets[c])))
    finally:
        _fill(dist[c], shell, np.inf)


def solve_all_channels(
    occupied: NDArray[np.int64], state_template: NDArray[np.uint8], owner: NDArray[np.uint8] | None,
    kappa: NDArray[np.float64],
    steps: NDArray[np.int64], lengths: NDArray[np.float64], seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64], deltas: NDArray[np.float64], n_buckets: NDArray[np.int64],
    uniform_kappa: NDArray[np.float64] | None, dist: NDArray[np.float64], pred: NDArray[np.int32], *, n_workers: int,
    crossing: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]],
    shell: NDArray[np.int64] | None = None, split: int = 0,
) -> None:
    """Every channel's shortest paths, the channels sharing ``n_workers`` threads as the module doc says.

    The arguments are :func:`~sss_core.solver.buckets.solve_slabs`'s, with
    ``state_template`` from :func:`channel_state`; the last ``split``
    channels are cut into ``n_workers`` slabs by ``owner``
    (:func:`~sss_core.solver.buckets.slab_owner`; None when none is split),
    as :func:`~sss_core.solver.choice.choose_algorithm` decides.
    The empty voxels of ``dist`` and ``pred`` must already hold +inf and -1:
    no solver writes there. ``shell`` is :func:`empty_shell` for the
    stencil's reach: −inf there during the solve, +inf again after it
    (whatever happens), which spares a test per edge out of the object.
    """
    if shell is None:
        shell = np.zeros(0, dtype=np.int64)
    n_channels = dist.shape[0]
    weights = np.zeros((n_channels, len(steps))) if uniform_kappa is None else uniform_kappa[:, None] * lengths[None, :]
    if split and owner is None:
        raise ValueError("A split channel needs the slab owner of its cut.")
    whole = list(range(n_channels - split))
    # None for a homogeneous medium: numba then compiles the kernel without the per-edge κ test.
    args = (state_template, occupied, None if uniform_kappa is not None else kappa, steps, lengths, weights, crossing,
            seed_index, seed_depth, deltas, n_buckets, dist, pred, shell)
    futures: list[Future[None]] = []
    if n_workers == 1 or len(whole) == 1:
        for c in whole:
            _solve_whole(c, *args)
    elif whole:
        pool = worker_pool(n_workers)
        futures = [pool.submit(_solve_whole, c, *args) for c in whole]
    try:
        # The split channel does not wait for the whole ones: its first phase's slabs queue behind them, each
        # starting on the first thread to come free, so a channel that runs late (a busy core) idles no thread.
        for c in range(n_channels - split, n_channels):
            assert owner is not None
            _fill(dist[c], shell, -np.inf)
            try:
                solve_slabs(occupied, owner, n_workers, kappa[c:c + 1], steps, lengths, seed_index,
                            seed_depth[c:c + 1], deltas[c:c + 1], n_buckets[c:c + 1],
                            None if uniform_kappa is None else uniform_kappa[c:c + 1], dist[c:c + 1], pred[c:c + 1],
                            n_workers=n_workers, empty_ready=True, crossing=crossing, init_in_caller=bool(futures))
            finally:
                _fill(dist[c], shell, np.inf)
    finally:
        for future in futures:
            future.result()
