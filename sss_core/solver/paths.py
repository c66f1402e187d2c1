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
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.solver.buckets import (
    MAX_RING_BUCKETS,
    best_split_axis,
    layer_owner,
    owner_from_layers,
    solve_slabs,
)
from sss_core.solver.channels import channel_state, empty_shell, solve_all_channels
from sss_core.solver.graph import edge_clearance, linear_offsets, stencil
from sss_core.solver.recycle import Recycler
from sss_core.solver.serial import solve_channels_serial
from sss_core.solver.threads import default_workers

Algorithm = Literal["auto", "parallel", "buckets", "heap"]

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
        "parallel", "buckets" or "heap".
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
    algorithm: str
    #: The voxels each edge crosses (:func:`~sss_core.solver.graph.edge_clearance`) as linear steps from its first end:
    #: edge k needs ``crossed_steps[crossed_start[k]:crossed_start[k + 1]]`` occupied (none for 6, 18 and 26).
    crossed_start: NDArray[np.int64]
    crossed_steps: NDArray[np.int64]
    #: 1 per voxel where no edge can be blocked (:func:`~sss_core.solver.paths.unobstructed_voxels`); ``(0,)`` if none can.
    unobstructed: NDArray[np.uint8]
    #: κ per channel of a homogeneous medium; the parallel solver then needs no κ field (``kappa`` is ``(C, 0)``).
    uniform_kappa: NDArray[np.float64] | None = None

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

    @functools.cached_property
    def occupied(self) -> NDArray[np.int64]:
        """Flat indices of the occupied voxels."""
        return np.flatnonzero(self.occupancy)

    @functools.cached_property
    def channel_state(self) -> NDArray[np.uint8]:
        """The whole-channel solver's state template: empty voxels marked (:func:`~sss_core.solver.channels.channel_state`)."""
        return channel_state(self.occupancy)

    @functools.cached_property
    def empty_shell(self) -> NDArray[np.int64]:
        """The empty voxels an edge can end in (:func:`~sss_core.solver.channels.empty_shell` for the stencil's reach)."""
        reach = int(np.abs(stencil(len(self.steps))).max())  # the stencil is named by its number of neighbours
        return empty_shell(self.occupancy.reshape(self.shape).view(bool), reach)

    def slab_layers(self, n_slabs: int) -> list[NDArray[np.uint8]]:
        """The parallel solver's slab of each grid layer, for a cut across each axis (made once per slab count)."""
        cache: dict[int, list[NDArray[np.uint8]]] = self.__dict__.setdefault("_slab_layers", {})
        if n_slabs not in cache:
            occupancy = self.occupancy.reshape(self.shape).view(bool)
            cache[n_slabs] = [layer_owner(occupancy, axis, n_slabs) for axis in range(3)]
        return cache[n_slabs]

    def slab_owner(self, n_slabs: int, axis: int) -> NDArray[np.uint8]:
        """The slab of every voxel for a cut across ``axis`` (made once per slab count and axis)."""
        cache: dict[tuple[int, int], NDArray[np.uint8]] = self.__dict__.setdefault("_slab_owners", {})
        if (n_slabs, axis) not in cache:
            occupancy = self.occupancy.reshape(self.shape).view(bool)
            cache[(n_slabs, axis)] = owner_from_layers(self.slab_layers(n_slabs)[axis], occupancy, axis)
        return cache[(n_slabs, axis)]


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
    no field is made at all (0.4 GB at resolution 256).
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
    if algorithm not in ("auto", "parallel", "buckets", "heap"):
        raise SSSInputError(f"Unknown solver algorithm '{algorithm}'; use auto, parallel, buckets or heap.")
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
    deltas = np.zeros(n_channels)
    n_buckets = np.zeros(n_channels, dtype=np.int64)
    used = "heap"
    if algorithm != "heap" and np.isfinite(k_min).all():
        lightest = lengths.min() * k_min
        heaviest = lengths.max() * k_max
        spans = np.divide(heaviest, lightest, out=np.full(n_channels, np.inf), where=lightest > 0)
        fits = (lightest > 0) & (spans + 3 < MAX_BUCKETS)
        if not fits.all() and algorithm in ("buckets", "parallel"):
            raise SSSInputError("The bucket solvers need every κ > 0 and a moderate κ contrast; use 'heap'.")
        if fits.all():
            deltas = lightest * (1.0 - 1e-9)
            n_buckets = (2 ** np.ceil(np.log2(np.floor(heaviest / deltas) + 3))).astype(np.int64)
            short_ring = bool(n_buckets.max() <= MAX_RING_BUCKETS)
            if algorithm == "parallel" and not short_ring:
                raise SSSInputError(
                    f"The parallel solver needs a κ contrast within each channel below about "
                    f"{(MAX_RING_BUCKETS - 3) * lengths.min() / lengths.max():.2f} with {neighbourhood} neighbours; "
                    f"this medium needs {int(n_buckets.max())} buckets, so use 'buckets'."
                )
            used = "parallel" if short_ring and algorithm in ("auto", "parallel") else "buckets"
    homogeneous = bool(np.isfinite(k_min).all() and np.all(k_min == k_max))
    if uniform and used != "parallel":
        # The serial solvers read κ per voxel.
        kappa_cf = occ_flat[None, :] * kappa.reshape(-1, 1)
    uniform_kappa = k_min.copy() if homogeneous else None
    return Medium(occupancy.shape, occ_flat, kappa_cf, steps, lengths, deltas, n_buckets, used,
                  np.array(crossed_start), crossed_steps, unobstructed_voxels(occupancy, neighbourhood), uniform_kappa)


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
    writes.
    """
    shape = (medium.n_channels, medium.occupancy.size)
    (dist, pred), ready = _OUTPUTS.take([(shape, np.float64), (shape, np.int32)], tag=medium.occupancy)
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


def solve_medium(medium: Medium, seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating]) -> OpticalPaths:
    """Shortest optical paths from seeds through a prepared medium."""
    n_channels = medium.n_channels
    seed_index, seed_depth = check_seeds(medium.occupancy, n_channels, seed_index, seed_depth)
    size = medium.occupancy.size
    depth_by_seed = np.ascontiguousarray(seed_depth.T)
    if medium.algorithm == "parallel":
        # The slab solver fills every entry itself, so any memory will do: recycle an earlier result's.
        dist, pred, empty_ready = _output_arrays(medium)
        if not empty_ready:
            dist.fill(np.inf)
            pred.fill(-1)

        def owner(n_slabs: int) -> NDArray[np.uint8]:
            axis = best_split_axis(medium.shape, medium.slab_layers(n_slabs), seed_index, n_slabs)
            return medium.slab_owner(n_slabs, axis)

        try:
            solve_all_channels(medium.occupied, medium.channel_state, owner, medium.kappa, medium.steps,
                               medium.lengths, seed_index, depth_by_seed, medium.deltas, medium.n_buckets,
                               medium.uniform_kappa, dist, pred, n_workers=default_workers(), crossing=medium.crossing,
                               shell=medium.empty_shell)
        except RuntimeError:  # a shape whose light paths cross the cut too often: one slab is always right
            # The solver never writes empty voxels, so they are ready whatever happened above.
            solve_slabs(medium.occupied, medium.slab_owner(1, 0), 1, medium.kappa, medium.steps, medium.lengths,
                        seed_index, depth_by_seed, medium.deltas, medium.n_buckets, medium.uniform_kappa, dist, pred,
                        n_workers=1, empty_ready=True, crossing=medium.crossing)
    else:
        dist = np.full((n_channels, size), np.inf)
        pred = np.full((n_channels, size), -1, dtype=np.int32)
        crossed_start, crossed_steps, unobstructed = medium.crossing
        # None where no edge crosses a voxel (6, 18, 26): the kernels are then compiled without the check.
        solve_channels_serial(medium.occupancy, medium.kappa, medium.steps, medium.lengths, crossed_start,
                              crossed_steps if len(crossed_steps) else None, unobstructed, seed_index, depth_by_seed,
                              medium.deltas, medium.n_buckets, medium.homogeneous, dist, pred)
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
    neighbourhood : {6, 18, 26, 98, 290}, default: 26
        The stencil (:mod:`sss_core.solver.graph`): 98 and 290 join voxels up to two
        or three apart along every primitive direction, cutting the worst
        overestimate of a straight optical length from 12.8 % (26) to 4.9 %
        and 2.5 %, for about 3.7× and 10× the edges.
    algorithm : {"auto", "parallel", "buckets", "heap"}, default: "auto"
        "auto" takes the first that applies of parallel, buckets and heap.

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
    medium = prepare_medium(occupancy, kappa, voxel_size, neighbourhood=neighbourhood, algorithm=algorithm)
    return solve_medium(medium, seed_index, seed_depth)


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
