"""Exact multi-source shortest optical paths on the voxel graph (numba).

For every channel c and occupied voxel v the solver returns

    D_c(v) = min over seeds s of [ d_s + τ_c(s → v) ],   d_s = −ln(E_s / I),

with τ the shortest-path cost of :mod:`sss_core.solver.graph`, and the predecessor of
v on that path, so the light path of any voxel can be traced back to its seed.
This is exactly Dijkstra from a virtual super-source joined to every seed by an
edge of weight d_s.

Three exact algorithms are used:

``parallel`` (default when it applies)
    The bucket queue below, with the grid cut into one slab per core and the
    slabs of all channels solved side by side, exchanging what crosses the
    cuts until nothing changes (see :mod:`sss_core.solver.buckets`). It
    needs a short ring of buckets, that is a κ contrast within a channel
    below about 3 with 26 neighbours (1.7 with 98, 1.07 with 290: the ring
    spans the longest edge over the shortest), as in every homogeneous
    material. A long edge of the 98 or 290 stencil may reach a slab that is
    not the next one; the exchange never assumes otherwise.
``buckets``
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

With ``buckets`` and ``heap`` the channels are independent and run in
parallel, one thread each (:mod:`sss_core.solver.serial`).

Which one runs, and how ``parallel`` shares the threads among the channels
(whole, or cut into slabs), is decided in one place,
:func:`sss_core.solver.choice.choose_algorithm`, and the result says which and
why (:attr:`OpticalPaths.algorithm`, :attr:`OpticalPaths.reason`).
:class:`NumbaSolver` is the :class:`Solver` interface over
:func:`prepare_medium` and :func:`solve_medium`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.solver.buckets import (
    SlabsUnsettled,
    best_split_axis,
    initialise_values,
    layer_owner,
    owner_from_layers,
    solve_slabs,
)
from sss_core.solver.channels import channel_state, empty_shell, solve_all_channels
from sss_core.solver.choice import Algorithm, Choice, EdgeRange, after_unsettled_split, choose_algorithm
from sss_core.solver.graph import edge_clearance, linear_offsets, stencil
from sss_core.solver.recycle import Recycler
from sss_core.solver.serial import solve_channels_serial
from sss_core.solver.threads import default_workers

_T = TypeVar("_T")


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
        "parallel", "buckets" or "heap" (:mod:`sss_core.solver.choice`).
    reason : str
        Why that algorithm, as :func:`~sss_core.solver.choice.choose_algorithm`
        says it ("asked for" when ``algorithm=`` named it).
    """

    depth_by_channel: NDArray[np.float64]
    predecessor_by_channel: NDArray[np.int32]
    algorithm: str
    reason: str = ""

    @property
    def optical_depth(self) -> NDArray[np.float64]:
        """D as ``(nx, ny, nz, C)`` (a view)."""
        return np.moveaxis(self.depth_by_channel, 0, -1)

    @property
    def predecessor(self) -> NDArray[np.int32]:
        """Predecessors as ``(nx, ny, nz, C)`` (a view)."""
        return np.moveaxis(self.predecessor_by_channel, 0, -1)


class DerivedArrays:
    """Arrays a medium derives from its grid on first use and keeps for its later solves (one per key).

    Owned by one :class:`Medium`; safe for two solves at once (the window and
    a comparison), which then make each array once.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._arrays: dict[object, Any] = {}

    def get(self, key: object, make: Callable[[], _T]) -> _T:
        """The array kept under ``key``, made by ``make()`` the first time."""
        with self._lock:
            if key not in self._arrays:
                self._arrays[key] = make()
            value: _T = self._arrays[key]
            return value


@dataclass(frozen=True, eq=False)
class Medium:
    """The graph and its edge weights prepared for solving, reusable across light changes.

    Build it with :func:`prepare_medium`; it depends on the grid, κ and the
    neighbourhood only, so moving the light reuses it. ``choice`` is what
    :func:`~sss_core.solver.choice.choose_algorithm` chose for it (made again
    at a solve only if the solver's threads have changed since).
    """

    shape: tuple[int, int, int]
    occupancy: NDArray[np.uint8]
    kappa: NDArray[np.float64]
    steps: NDArray[np.int64]
    lengths: NDArray[np.float64]
    #: The voxels each edge crosses (:func:`~sss_core.solver.graph.edge_clearance`) as linear steps from its first end:
    #: edge k needs ``crossed_steps[crossed_start[k]:crossed_start[k + 1]]`` occupied (none for 6, 18 and 26).
    crossed_start: NDArray[np.int64]
    crossed_steps: NDArray[np.int64]
    #: 1 per voxel where no edge can be blocked (:func:`~sss_core.solver.paths.unobstructed_voxels`); ``(0,)`` if none can.
    unobstructed: NDArray[np.uint8]
    #: What the selection rules read of this medium, and what ``algorithm=`` asked for.
    edges: EdgeRange
    requested: Algorithm
    choice: Choice
    #: κ per channel of a homogeneous medium; the parallel solver then needs no κ field (``kappa`` is ``(C, 0)``).
    uniform_kappa: NDArray[np.float64] | None = None
    derived: DerivedArrays = field(default_factory=DerivedArrays, repr=False)

    @property
    def algorithm(self) -> str:
        """The chosen algorithm's name (:attr:`choice`)."""
        return self.choice.name

    @property
    def deltas(self) -> NDArray[np.float64]:
        """Bucket width per channel (0 for the heap)."""
        return self.choice.deltas

    @property
    def n_buckets(self) -> NDArray[np.int64]:
        """Ring length per channel (0 for the heap)."""
        return self.choice.n_buckets

    @property
    def homogeneous(self) -> bool:
        """True when κ is the same in every occupied voxel (per channel)."""
        return self.uniform_kappa is not None

    @property
    def crossing(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]]:
        """``(crossed_start, crossed_steps, unobstructed)``: what the solvers need to skip blocked edges."""
        return self.crossed_start, self.crossed_steps, self.unobstructed

    @property
    def n_channels(self) -> int:
        """Number of channels C."""
        return int(self.kappa.shape[0])

    @property
    def occupied(self) -> NDArray[np.int64]:
        """Flat indices of the occupied voxels."""
        return self.derived.get("occupied", lambda: np.flatnonzero(self.occupancy))

    @property
    def channel_state(self) -> NDArray[np.uint8]:
        """The whole-channel solver's state template: empty voxels marked (:func:`~sss_core.solver.channels.channel_state`)."""
        return self.derived.get("channel_state", lambda: channel_state(self.occupancy))

    @property
    def empty_shell(self) -> NDArray[np.int64]:
        """The empty voxels an edge can end in (:func:`~sss_core.solver.channels.empty_shell` for the stencil's reach)."""
        def make() -> NDArray[np.int64]:
            reach = int(np.abs(stencil(len(self.steps))).max())  # the stencil is named by its number of neighbours
            return empty_shell(self.occupancy.reshape(self.shape).view(bool), reach)

        return self.derived.get("empty_shell", make)

    def slab_layers(self, n_slabs: int) -> list[NDArray[np.uint8]]:
        """The parallel solver's slab of each grid layer, for a cut across each axis (made once per slab count)."""
        occupancy = self.occupancy.reshape(self.shape).view(bool)
        return self.derived.get(("slab_layers", n_slabs),
                                lambda: [layer_owner(occupancy, axis, n_slabs) for axis in range(3)])

    def slab_owner(self, n_slabs: int, axis: int) -> NDArray[np.uint8]:
        """The slab of every voxel for a cut across ``axis`` (made once per slab count and axis)."""
        layers = self.slab_layers(n_slabs)[axis]
        occupancy = self.occupancy.reshape(self.shape).view(bool)
        return self.derived.get(("slab_owner", n_slabs, axis), lambda: owner_from_layers(layers, occupancy, axis))


def prepare_medium(
    occupancy: NDArray[np.bool_],
    kappa: NDArray[np.floating],
    voxel_size: float,
    *,
    neighbourhood: int = 26,
    algorithm: Algorithm = "auto",
) -> Medium:
    """Validate a grid and κ field and choose the algorithm (see :func:`shortest_optical_paths`).

    ``kappa`` is a field ``(nx, ny, nz[, C])``, or ``(C,)``: one value per
    channel in every occupied voxel. With the latter and the parallel solver
    no field is made at all (0.4 GB at resolution 256). The algorithm is
    :func:`~sss_core.solver.choice.choose_algorithm`'s for the solver's
    threads now.
    """
    occupancy = np.asarray(occupancy, dtype=bool)
    if occupancy.ndim != 3:
        raise SSSInputError(f"The occupancy grid must be 3-D; got shape {occupancy.shape}.")
    if occupancy[[0, -1]].any() or occupancy[:, [0, -1]].any() or occupancy[:, :, [0, -1]].any():
        raise SSSInputError("The occupancy grid must have an empty outer layer of voxels (padding).")
    kappa = np.asarray(kappa, dtype=np.float64)
    uniform = kappa.ndim == 1
    if uniform:
        if not np.all(np.isfinite(kappa)) or np.any(kappa < 0):
            raise SSSInputError("The attenuation coefficient must be finite and non-negative everywhere.")
        kappa = kappa.reshape(1, 1, 1, -1)
    elif kappa.ndim == 3:
        kappa = kappa[..., None]
    if not uniform and kappa.shape[:3] != occupancy.shape:
        raise SSSInputError(f"The kappa field {kappa.shape} does not match the grid {occupancy.shape}.")
    if not np.isfinite(voxel_size) or voxel_size <= 0:
        raise SSSInputError(f"The voxel size must be positive; got {voxel_size}.")
    n_channels = kappa.shape[3]
    offsets = stencil(neighbourhood)
    steps = linear_offsets(occupancy.shape, offsets)
    lengths = voxel_size * np.linalg.norm(offsets, axis=1)
    crossed_start, crossed = edge_clearance(neighbourhood)
    crossed_steps = linear_offsets(occupancy.shape, crossed)
    occ_flat = np.ascontiguousarray(occupancy.reshape(-1)).view(np.uint8)
    k_min, k_max = np.empty(n_channels), np.empty(n_channels)
    if uniform:
        values = kappa.reshape(-1)
        occupied = bool(occ_flat.any())
        k_min[:] = values if occupied else np.inf
        k_max[:] = values if occupied else -np.inf
        kappa_cf = np.zeros((n_channels, 0))
    else:
        kappa_cf = np.ascontiguousarray(np.moveaxis(kappa, -1, 0)).reshape(n_channels, -1)  # no copy if channel-first
        if not _kappa_range(kappa_cf, occ_flat, k_min, k_max):
            raise SSSInputError("The attenuation coefficient must be finite and non-negative everywhere.")
    edges = EdgeRange(lightest=lengths.min() * k_min, heaviest=lengths.max() * k_max,
                      n_occupied=int(np.count_nonzero(occ_flat)), neighbourhood=neighbourhood,
                      shortest_over_longest=float(lengths.min() / lengths.max()))
    choice = choose_algorithm(edges, n_workers=default_workers(), requested=algorithm)
    homogeneous = bool(np.isfinite(k_min).all() and np.all(k_min == k_max))
    if uniform and choice.name != "parallel":
        # The serial solvers read κ per voxel.
        kappa_cf = occ_flat[None, :] * kappa.reshape(-1, 1)
    uniform_kappa = k_min.copy() if homogeneous else None
    return Medium(shape=occupancy.shape, occupancy=occ_flat, kappa=kappa_cf, steps=steps, lengths=lengths,
                  crossed_start=np.array(crossed_start), crossed_steps=crossed_steps,
                  unobstructed=unobstructed_voxels(occupancy, neighbourhood), edges=edges, requested=algorithm,
                  choice=choice, uniform_kappa=uniform_kappa)


def unobstructed_voxels(occupancy: NDArray[np.bool_], neighbourhood: int) -> NDArray[np.uint8]:
    """Flat C-order 1 where no stencil edge from the voxel can cross an empty voxel; 0 elsewhere.

    That is an occupied voxel all of whose voxels that some edge from it
    crosses (:func:`~sss_core.solver.graph.edge_clearance`, within its 3×3×3 cube for
    98 and 5×5×5 for 290) are occupied too: deep in the object the solvers then
    skip the per-edge check, which only the object's outer layers need. Empty
    (shape ``(0,)``) for the stencils whose edges cross no voxel.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import unobstructed_voxels
    >>> occupancy = np.zeros((7, 7, 7), bool); occupancy[1:6, 1:6, 1:6] = True
    >>> unobstructed_voxels(occupancy, 98).reshape(7, 7, 7)[:, 3, 3].tolist()
    [0, 0, 1, 1, 1, 0, 0]
    >>> unobstructed_voxels(occupancy, 26).shape
    (0,)
    """
    _, crossed = edge_clearance(neighbourhood)
    if len(crossed) == 0:
        return np.zeros(0, dtype=np.uint8)
    occupancy = np.asarray(occupancy, dtype=bool)
    cells = np.unique(crossed, axis=0)
    flat = np.ascontiguousarray(occupancy.reshape(-1)).view(np.uint8)
    out = np.zeros(flat.shape[0], dtype=np.uint8)
    _mark_unobstructed(flat, occupancy.shape[0], occupancy.shape[1], occupancy.shape[2], int(np.abs(cells).max()),
                       linear_offsets(occupancy.shape, cells), out)
    return out


@numba.njit(cache=True, nogil=True)
def _mark_unobstructed(occupancy: NDArray[np.uint8], nx: int, ny: int, nz: int, reach: int,
                       steps: NDArray[np.int64], out: NDArray[np.uint8]) -> None:
    """out[v] = 1 for each occupied v at least ``reach`` from the grid's border whose ``steps`` are all occupied.

    The crossed voxels reach ``reach`` along every axis in both directions,
    so a voxel nearer the border has one outside the grid and stays 0.
    """
    for x in range(reach, nx - reach):
        for y in range(reach, ny - reach):
            row = (x * ny + y) * nz
            for z in range(reach, nz - reach):
                v = row + z
                if occupancy[v] == 0:
                    continue
                clear = np.uint8(1)
                for c in range(steps.shape[0]):
                    if occupancy[v + steps[c]] == 0:
                        clear = np.uint8(0)
                        break
                out[v] = clear


#: Output arrays of earlier solves, for reuse once nothing else holds them (fresh pages cost ~10 % of a solve);
#: grids up to 3 × 4 000 000 voxels times channels (resolution ~160), so large grids keep no spare copy.
_OUTPUTS = Recycler(keep=3, max_entries=2 * 3 * 4_000_000)


def _output_arrays(medium: Medium) -> tuple[NDArray[np.float64], NDArray[np.int32], bool]:
    """D and predecessor arrays ``(C, n)`` for a solve, and whether their empty voxels already hold inf and -1.

    A recycled pair (:class:`~sss_core.solver.recycle.Recycler`) is ready when its
    last solve was on this medium's grid, whose empty voxels the solver never
    writes; after a solve on another grid of the same shape only that grid's
    occupied voxels are set to inf and -1 again (a new shape of a deforming
    object), not the whole arrays.
    """
    shape = (medium.n_channels, medium.occupancy.size)
    (dist, pred), ready, written = _OUTPUTS.take([(shape, np.float64), (shape, np.int32)], tag=medium.occupancy,
                                                 written=medium.occupied)
    if not ready and written is not None:
        for c in range(shape[0]):
            initialise_values(written, dist[c], pred[c])
        ready = True
    return dist, pred, ready


@numba.njit(cache=True, nogil=True)
def _kappa_range(kappa: NDArray[np.float64], occupancy: NDArray[np.uint8], k_min: NDArray[np.float64],
                 k_max: NDArray[np.float64]) -> bool:
    """κ's range over the occupied voxels per channel (inf, -inf if none); False if any κ is negative or not finite."""
    for c in range(kappa.shape[0]):
        low, high = np.inf, -np.inf
        for i in range(kappa.shape[1]):
            value = kappa[c, i]
            if not (value >= 0.0 and value < np.inf):
                return False
            if occupancy[i]:
                low = min(low, value)
                high = max(high, value)
        k_min[c] = low
        k_max[c] = high
    return True


def check_seeds(occupancy: NDArray[np.uint8], n_channels: int, seed_index: NDArray[np.integer],
                seed_depth: NDArray[np.floating]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Seeds as ``(k,)`` int64 indices and ``(k, C)`` depths, each refused in one sentence when unusable.

    ``occupancy`` is the flat C-order grid; a seed must be an occupied voxel with a finite depth.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import check_seeds
    >>> index, depth = check_seeds(np.array([0, 1, 1], np.uint8), 3, np.array([2]), np.array([0.5]))
    >>> index.tolist(), depth.tolist()
    ([2], [[0.5, 0.5, 0.5]])
    """
    index: NDArray[np.int64] = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    depth: NDArray[np.float64] = np.asarray(seed_depth, dtype=np.float64)
    if depth.ndim == 1:
        depth = np.repeat(depth[:, None], n_channels, axis=1)
    if depth.shape != (len(index), n_channels):
        raise SSSInputError(f"seed_depth must be (k,) or (k, {n_channels}); got {depth.shape}.")
    if len(index) and (index.min() < 0 or index.max() >= occupancy.size):
        raise SSSInputError("A seed index lies outside the grid.")
    if len(index) and not occupancy[index].all():
        raise SSSInputError("A seed lies in an empty voxel; seeds must be occupied voxels.")
    if not np.all(np.isfinite(depth)):
        raise SSSInputError("Seed depths must be finite; a seed with no light should be left out.")
    return index, depth


def current_choice(medium: Medium) -> Choice:
    """The medium's :class:`~sss_core.solver.choice.Choice` for the solver's threads now (made again if they changed)."""
    n_workers = default_workers()
    if medium.choice.n_workers == n_workers:
        return medium.choice
    return medium.derived.get(("choice", n_workers), lambda: choose_algorithm(medium.edges, n_workers=n_workers,
                                                                             requested=medium.requested))


def solve_medium(medium: Medium, seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating]) -> OpticalPaths:
    """Shortest optical paths from seeds through a prepared medium, by the algorithm chosen for it.

    The result's ``algorithm`` and ``reason`` say which and why
    (:func:`~sss_core.solver.choice.choose_algorithm`).
    """
    n_channels = medium.n_channels
    seed_index, seed_depth = check_seeds(medium.occupancy, n_channels, seed_index, seed_depth)
    choice = current_choice(medium)
    dist, pred, choice = _RUNNERS[choice.name](medium, choice, seed_index, np.ascontiguousarray(seed_depth.T))
    return OpticalPaths(dist.reshape(n_channels, *medium.shape), pred.reshape(n_channels, *medium.shape),
                        choice.name, choice.reason)


def _run_parallel(medium: Medium, choice: Choice, seed_index: NDArray[np.int64],
                  depth_by_seed: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int32], Choice]:
    """Whole channels one per thread, the left-over ones cut into slabs (:mod:`sss_core.solver.channels`)."""
    # The slab solver fills every entry itself, so any memory will do: recycle an earlier result's.
    dist, pred, empty_ready = _output_arrays(medium)
    if not empty_ready:
        dist.fill(np.inf)
        pred.fill(-1)
    if choice.n_slabs == 1 and choice.split_channels:  # after an unsettled cut: every channel in one slab
        # The solver never writes empty voxels, so they are ready whatever an earlier try did.
        solve_slabs(medium.occupied, medium.slab_owner(1, 0), 1, medium.kappa, medium.steps, medium.lengths,
                    seed_index, depth_by_seed, choice.deltas, choice.n_buckets, medium.uniform_kappa, dist, pred,
                    n_workers=1, empty_ready=True, crossing=medium.crossing)
        return dist, pred, choice
    owner = None
    if choice.split_channels:
        axis = best_split_axis(medium.shape, medium.slab_layers(choice.n_slabs), seed_index, choice.n_slabs)
        owner = medium.slab_owner(choice.n_slabs, axis)
    try:
        solve_all_channels(medium.occupied, medium.channel_state, owner, medium.kappa, medium.steps,
                           medium.lengths, seed_index, depth_by_seed, choice.deltas, choice.n_buckets,
                           medium.uniform_kappa, dist, pred, n_workers=choice.n_workers,
                           split=choice.split_channels, crossing=medium.crossing, shell=medium.empty_shell)
    except SlabsUnsettled:  # a shape whose light paths cross the cut too often: one slab is always right
        return _run_parallel(medium, after_unsettled_split(choice), seed_index, depth_by_seed)
    return dist, pred, choice


def _run_serial(medium: Medium, choice: Choice, seed_index: NDArray[np.int64],
                depth_by_seed: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int32], Choice]:
    """The bucket queue or the heap, one thread per channel (:mod:`sss_core.solver.serial`)."""
    n_channels, size = medium.n_channels, medium.occupancy.size
    dist = np.full((n_channels, size), np.inf)
    pred = np.full((n_channels, size), -1, dtype=np.int32)
    crossed_start, crossed_steps, unobstructed = medium.crossing
    # None where no edge crosses a voxel (6, 18, 26): the kernels are then compiled without the check.
    # A channel whose bucket width is 0 (all of them for the heap) runs the heap.
    solve_channels_serial(medium.occupancy, medium.kappa, medium.steps, medium.lengths, crossed_start,
                          crossed_steps if len(crossed_steps) else None, unobstructed, seed_index, depth_by_seed,
                          choice.deltas, choice.n_buckets, medium.homogeneous, dist, pred)
    return dist, pred, choice


#: The algorithms behind :func:`solve_medium`, by the names :func:`~sss_core.solver.choice.choose_algorithm` gives.
_RUNNERS: dict[str, Callable[[Medium, Choice, NDArray[np.int64], NDArray[np.float64]],
                             tuple[NDArray[np.float64], NDArray[np.int32], Choice]]] = {
    "parallel": _run_parallel,
    "buckets": _run_serial,
    "heap": _run_serial,
}


class Solver(Protocol):
    """What a backend solves with: a medium prepared once per grid, κ and stencil, then solved per light.

    :class:`NumbaSolver` is the CPU's; every algorithm it can run sits behind
    it, chosen by :func:`~sss_core.solver.choice.choose_algorithm`.
    """

    name: str

    def prepare(self, occupancy: NDArray[np.bool_], kappa: NDArray[np.floating], voxel_size: float, *,
                neighbourhood: int = 26) -> Any:
        """The medium for a grid, κ and stencil (reused while the light moves)."""
        ...

    def solve(self, medium: Any, seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating]) -> OpticalPaths:
        """The shortest optical paths from the seeds, with the algorithm and the reason it was chosen."""
        ...


@dataclass(frozen=True)
class NumbaSolver:
    """The CPU solver (numba): :func:`prepare_medium` and :func:`solve_medium` behind the :class:`Solver` interface.

    Parameters
    ----------
    algorithm : {"auto", "parallel", "buckets", "heap"}, default: "auto"
        ``"auto"`` lets :func:`~sss_core.solver.choice.choose_algorithm`
        choose; another name is an override, recorded as "asked for".

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import NumbaSolver
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> seed = np.array([np.ravel_multi_index((1, 1, 1), occ.shape)])
    >>> solver = NumbaSolver()
    >>> paths = solver.solve(solver.prepare(occ, np.array([0.5]), 2.0, neighbourhood=6), seed, np.array([0.0]))
    >>> paths.algorithm, paths.optical_depth[1:6, 1, 1, 0].tolist()
    ('parallel', [0.0, 1.0, 2.0, 3.0, 4.0])
    >>> heap = NumbaSolver("heap")
    >>> heap.solve(heap.prepare(occ, np.array([0.5]), 2.0), seed, np.array([0.0])).reason
    'asked for'
    """

    algorithm: Algorithm = "auto"
    name: str = "numba"

    def prepare(self, occupancy: NDArray[np.bool_], kappa: NDArray[np.floating], voxel_size: float, *,
                neighbourhood: int = 26) -> Medium:
        """:func:`prepare_medium` with this solver's ``algorithm``."""
        return prepare_medium(occupancy, kappa, voxel_size, neighbourhood=neighbourhood, algorithm=self.algorithm)

    def solve(self, medium: Medium, seed_index: NDArray[np.integer],
              seed_depth: NDArray[np.floating]) -> OpticalPaths:
        """:func:`solve_medium`."""
        return solve_medium(medium, seed_index, seed_depth)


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
    neighbourhood : {6, 18, 26, 98, 290}, default: 26
        The stencil (:mod:`sss_core.solver.graph`): 98 and 290 join voxels up to two
        or three apart along every primitive direction, cutting the worst
        overestimate of a straight optical length from 12.8 % (26) to 4.9 %
        and 2.5 %, for about 3.7× and 10× the edges.
    algorithm : {"auto", "parallel", "buckets", "heap"}, default: "auto"
        "auto" lets :func:`~sss_core.solver.choice.choose_algorithm` choose (the
        first that applies of parallel, buckets and heap); another name is an
        override, recorded as the result's reason "asked for".

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import shortest_optical_paths
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> kappa = np.full((7, 3, 3, 1), 0.5)
    >>> seed = np.ravel_multi_index((1, 1, 1), occ.shape)
    >>> paths = shortest_optical_paths(occ, kappa, 2.0, np.array([seed]), np.array([0.0]), neighbourhood=6)
    >>> paths.optical_depth[1:6, 1, 1, 0]
    array([0., 1., 2., 3., 4.])
    """
    solver = NumbaSolver(algorithm)
    return solver.solve(solver.prepare(occupancy, kappa, voxel_size, neighbourhood=neighbourhood), seed_index,
                        seed_depth)


def trace_path(paths: OpticalPaths, voxel: int, *, channel: int = 0) -> NDArray[np.int64]:
    """Linear indices of the voxels on the light path from ``voxel`` back to its seed.

    The first element is ``voxel``, the last the seed. Empty when the voxel is
    unreachable or empty.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import shortest_optical_paths, trace_path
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
