"""The route a seed's light takes inside one part: round a bend through the medium, not straight across its air.

The spreading model's sum (:mod:`sss_core.shading.seed_sum`) gives a voxel v
the light of every seed s of its part at the straight distance,
Φ_s·R_d(|x_v − x_s|). Where the straight line leaves the medium, as between
the arms of a U, light must go round through the medium instead, and the
distance it diffuses is the route's, not the line's. This module corrects the
sum there, and only there::

    M'(v) = M(v) + Σ_c Σ_{s ∈ c} Φ_s [K(max(r_s, g_c(v))) − K(r_s)],    r_s = |x_v − x_s|,       (1)

where the seeds are grouped into clusters c (the cells of 2f voxels a side
that hold them, f below), g_c(v) is the length of the shortest route from
cluster c's seeds to v through the occupied voxels, and K is the profile the
sum uses (the near table within three voxels, the Gaussians beyond). Since
the sum is linear in the seeds, (1) is the whole sum with each cluster's
share recomputed at the route's length wherever that is longer than the
line; elsewhere a term is zero.

**The routes.** On a grid coarser by a factor f (a coarse cell is occupied
when any of its f³ voxels is; about 16 cells along the longest side, f = 6
at R=96), a route is a chain of the 26 neighbours, of lengths 1, √2, √3
cells, from a cell holding one of the cluster's seeds. Every cluster's
search runs at once (:func:`cluster_routes`: sweeps over the cells, each
holding the clusters' distances side by side, until nothing changes; the
same distances as Dijkstra's). Such a route overestimates a straight line
by at most 12.8 % (:data:`CHAMFER_RATIO`), and a voxel lies up to half a
cell's diagonal from its cell's centre, so the route length used is::

    g_c(v) = (route − slack) / 1.128,   slack = 1.128·√3·f·h + f·h + h,

which is never above the straight line to any seed of the cluster on a
convex body: there (1) adds exactly zero, and :func:`route_correction`
says so, so that the sum stays today's bit for bit. A gap of air narrower
than about 2f voxels may be closed on the coarse grid, and a route shorter
than its line by the slack (about 1 mm at R=96 on 5 mm) counts as straight.

**Far clusters.** Beyond 2.5 times a cluster's radius its seeds are taken at
their flux-weighted centre (one term instead of one per seed); nearer, each
seed has its own term. A voxel keeps at least the light its routes bring it
(the sum's own approximation, a few per cent, could otherwise take it below).
"""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict
from collections.abc import Callable
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.medium.optics import dipole_disc_reflectance, dipole_profile
from sss_core.shading.seed_sum import NEAR_RADIUS, sum_plan

#: The most a route of 26-neighbour steps (lengths 1, √2, √3) exceeds the straight line, as a ratio: along (3, 1, 1).
CHAMFER_RATIO = 1.1281

#: The route searches' grid has at most about this many cells along its longest side.
ROUTE_GRID_SIDE = 16

#: Beyond this many of its radii a cluster's seeds are taken at their centre.
FAR_RADII = 2.5

#: Table steps per voxel for the profile beyond the near table.
TABLE_STEPS = 8


class Clusters(NamedTuple):
    """The seeds grouped into the cells of a coarse grid, in voxel units."""

    start: NDArray[np.int64]  # (m + 1,) cluster c's seeds are order[start[c]:start[c + 1]]
    order: NDArray[np.int64]  # (k,) positions in the seed arrays, cluster by cluster
    centre: NDArray[np.float64]  # (m, 3) flux-weighted centre, voxels
    radius: NDArray[np.float64]  # (m,) the farthest seed from the centre, voxels
    flux: NDArray[np.float64]  # (m,) the cluster's flux


def route_factor(shape: tuple[int, ...]) -> int:
    """f: the route searches' grid is coarser than the voxels by this factor (1 up to a grid of 24 voxels a side)."""
    return max(1, int(round(max(shape) / ROUTE_GRID_SIDE)))


class RouteGrid(NamedTuple):
    """The route searches' coarse cells: f³ voxels each, occupied when any of them is."""

    shape: tuple[int, int, int]  # the voxels' grid
    factor: int
    cell_id: NDArray[np.int32]  # (nx, ny, nz) the occupied cells' numbers, −1 where empty
    where: NDArray[np.int64]  # (cells, 3) each occupied cell's indices


#: The coarse cells of recent grids, by a digest of their occupancy (a frame that moves the light makes none).
_GRIDS: OrderedDict[bytes, RouteGrid] = OrderedDict()


def route_grid(occupancy: NDArray[np.bool_]) -> RouteGrid:
    """The coarse cells of :func:`route_factor` for this grid, kept for the last few grids.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.routes import route_grid
    >>> grid = route_grid(np.ones((4, 4, 4), bool))
    >>> grid.factor, len(grid.where)
    (1, 64)
    """
    occupancy = np.ascontiguousarray(occupancy, dtype=np.bool_)
    key = hashlib.blake2b(np.packbits(occupancy).tobytes() + repr(occupancy.shape).encode(), digest_size=16).digest()
    if key in _GRIDS:
        _GRIDS.move_to_end(key)
        return _GRIDS[key]
    f = route_factor(occupancy.shape)
    if f > 1:
        padded = np.pad(occupancy, [(0, (-n) % f) for n in occupancy.shape])
        nx, ny, nz = (n // f for n in padded.shape)
        coarse = padded.reshape(nx, f, ny, f, nz, f).any(axis=(1, 3, 5))
    else:
        coarse = occupancy
    cell_id = np.full(coarse.shape, -1, dtype=np.int32)
    cell_id[coarse] = np.arange(int(np.count_nonzero(coarse)), dtype=np.int32)
    nx, ny, nz = occupancy.shape
    found = RouteGrid((int(nx), int(ny), int(nz)), f, cell_id, np.ascontiguousarray(np.argwhere(coarse), dtype=np.int64))
    _GRIDS[key] = found
    while len(_GRIDS) > 3:
        _GRIDS.popitem(last=False)
    return found


def cluster_seeds(seed_ijk: NDArray[np.int64], flux: NDArray[np.float64], cell: int) -> Clusters:
    """The seeds grouped by the cell of side ``cell`` voxels that holds them.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.routes import cluster_seeds
    >>> clusters = cluster_seeds(np.array([[0, 0, 0], [1, 1, 1], [9, 0, 0]]), np.ones(3), 4)
    >>> clusters.start.tolist(), clusters.flux.tolist()
    ([0, 2, 3], [2.0, 1.0])
    """
    block = seed_ijk // cell
    side = int(block.max(initial=0)) + 1
    _, inverse = np.unique((block[:, 0] * side + block[:, 1]) * side + block[:, 2], return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable").astype(np.int64)
    counts = np.bincount(inverse)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    weight = np.maximum(flux, 1e-300)
    total = np.bincount(inverse, weights=weight)
    centre = np.stack([np.bincount(inverse, weights=weight * seed_ijk[:, a]) for a in range(3)], axis=1) / total[:, None]
    spread = np.linalg.norm(seed_ijk - centre[inverse], axis=1)
    radius = np.zeros(len(counts))
    np.maximum.at(radius, inverse, spread)
    return Clusters(start, order, centre, radius, np.asarray(np.bincount(inverse, weights=flux), dtype=np.float64))


def route_correction(
    grid: RouteGrid,
    voxel_size: float,
    seed_index: NDArray[np.integer],
    flux: NDArray[np.floating],
    voxels: NDArray[np.integer],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]] | None:
    """The sum's change (1) at ``voxels``, the light the routes bring there (``(C, n)`` each), and where it changed.

    ``seed_index``, ``flux`` and ``voxels`` are as :func:`~sss_core.shading.seed_sum.dipole_seed_sum`'s, all
    in one connected part of the grid whose coarse cells ``grid`` holds (:func:`route_grid`). None when no voxel lies farther from a cluster by its route than by
    the straight line (a convex part), so that the caller keeps the sum as it is.
    """
    shape, f, cell_id = grid.shape, grid.factor, grid.cell_id
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    voxels = np.asarray(voxels, dtype=np.int64).reshape(-1)
    flux = np.ascontiguousarray(flux, dtype=np.float64).reshape(-1)
    if len(seed_index) == 0 or len(voxels) == 0:
        return None
    seed_ijk = np.stack(np.unravel_index(seed_index, shape), axis=1).astype(np.int64)
    voxel_ijk = np.stack(np.unravel_index(voxels, shape), axis=1).astype(np.int64)
    clusters = cluster_seeds(seed_ijk, flux, 2 * f)
    sources = cell_id[tuple((seed_ijk[clusters.order] // f).T)].astype(np.int64)
    routes = cluster_routes(cell_id, grid.where, clusters.start, sources)  # (m, cells), in cells
    voxel_cell = cell_id[tuple((voxel_ijk // f).T)].astype(np.int64)
    slack = CHAMFER_RATIO * np.sqrt(3.0) * f + f + 1.0  # voxels
    h = float(voxel_size)
    ss = np.asarray(sigma_s_prime, dtype=np.float64).reshape(-1)
    sa = np.asarray(sigma_a, dtype=np.float64).reshape(-1)
    extent = float(np.sqrt(sum(n * n for n in shape)))
    near, far = _profile_tables(tuple(ss), tuple(sa), h, extent, float(A))
    change = np.zeros((len(ss), len(voxels)))
    routed = np.zeros((len(ss), len(voxels)))
    cut = np.zeros(len(voxels), dtype=np.bool_)
    cell_start, clusters_of_cell = cell_clusters(routes, grid.where, float(f), slack, CHAMFER_RATIO, clusters.centre,
                                                 clusters.radius)
    if len(clusters_of_cell) == 0:
        return None  # every route runs near its line: the sum stands as it is
    correct_sum(voxel_ijk.astype(np.float64), voxel_cell, routes, cell_start, clusters_of_cell, float(f), slack,
                CHAMFER_RATIO,
                          clusters.start, clusters.order, clusters.centre, clusters.radius, clusters.flux,
                          seed_ijk, flux, near, far, float(TABLE_STEPS), FAR_RADII, change, routed, cut)
    return (change, routed, cut) if cut.any() else None


@functools.lru_cache(maxsize=8)
def _profile_tables(sigma_s_prime: tuple[float, ...], sigma_a: tuple[float, ...], h: float, extent: float,
                    A: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """K as the sum gives it: ``near[c, |o|²]`` within the near table (exact), ``far[c, i]`` at r = i/steps voxels.

    Beyond the near table the sum gives the Gaussians' fit, so ``far`` holds that; within it, at r ≤ 3 voxels
    where an argument is not a voxel's offset (a route's length), ``far`` holds the exact profile.
    """
    plan = sum_plan(sigma_s_prime, sigma_a, h, h * extent, A)
    ss, sa = np.asarray(sigma_s_prime), np.asarray(sigma_a)
    squared = np.arange(NEAR_RADIUS**2 + 1, dtype=np.float64)
    near = dipole_profile(h * np.sqrt(squared), ss, sa, A=A).T.copy()
    near[:, 0] = dipole_disc_reflectance(h / np.sqrt(np.pi), ss, sa, A=A) / (h * h)
    r = np.arange(int(np.ceil(extent * TABLE_STEPS)) + 2) / TABLE_STEPS  # voxels
    fit = (np.exp(-(h * r[:, None]) ** 2 / (2.0 * plan.widths[None, :] ** 2)) @ plan.weights.T).T
    inside = r <= NEAR_RADIUS
    exact = dipole_profile(h * np.maximum(r[inside], 0.5), ss, sa, A=A).T
    far = np.ascontiguousarray(np.where(inside[None, :], np.pad(exact, ((0, 0), (0, len(r) - exact.shape[1]))), fit))
    return np.ascontiguousarray(near), far


# The numba kernels: one shortest-route search per cluster on the coarse cells, and the sum's change (1).

_STEPS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)],
                  dtype=np.int64)
_LENGTHS = np.sqrt(np.sum(_STEPS**2, axis=1)).astype(np.float64)


@numba.njit(cache=True, nogil=True)
def cluster_routes(cell_id: NDArray[np.int32], where: NDArray[np.int64], start: NDArray[np.int64],
                   sources: NDArray[np.int64]) -> NDArray[np.float32]:
    """``(m, cells)`` the shortest route (cells, 26 neighbours) from each cluster's sources to every occupied cell.

    Every cluster at once: each cell holds its m distances side by side, and sweeps over the cells, in
    index order taking the 13 neighbours before a cell and then backwards the 13 after it, relax them all
    until a pair of sweeps changes nothing (a route with more turns needs more sweeps; on the U, four).
    """
    nx, ny, nz = cell_id.shape
    n_cells = where.shape[0]
    m = start.shape[0] - 1
    dist = np.full((n_cells, m), np.inf, dtype=np.float32)
    for c in range(m):
        for q in range(start[c], start[c + 1]):
            dist[sources[q], c] = 0.0
    steps, lengths = _STEPS, _LENGTHS.astype(np.float32)
    changed = True
    while changed:
        changed = False
        for direction in (1, -1):
            for t in range(n_cells):
                u = t if direction == 1 else n_cells - 1 - t  # the cells are numbered in index order
                i, j, k = where[u, 0], where[u, 1], where[u, 2]
                mine = dist[u]
                for s in range(26):
                    if (s < 13) != (direction == 1):
                        continue  # the first 13 steps lead to cells before this one, the last 13 after
                    a, b, e = i + steps[s, 0], j + steps[s, 1], k + steps[s, 2]
                    if a < 0 or b < 0 or e < 0 or a >= nx or b >= ny or e >= nz:
                        continue
                    w = cell_id[a, b, e]
                    if w < 0:
                        continue
                    theirs = dist[w]
                    step = lengths[s]
                    for c in range(m):
                        through = theirs[c] + step
                        if through < mine[c]:
                            mine[c] = through
                            changed = True
    return np.ascontiguousarray(dist.T)


@numba.njit(cache=True, nogil=True)
def cell_clusters(routes: NDArray[np.float32], where: NDArray[np.int64], f: float, slack: float, ratio: float,
                  centre: NDArray[np.float64], radius: NDArray[np.float64]
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Per coarse cell, the clusters whose route may exceed the line to some voxel of it (``start``, ``clusters``).

    A cell's voxels lie within half its diagonal of its centre, so a cluster whose route length (:mod:`routes`'
    ``g``) stays below the centres' distance less the two radii changes none of them.
    """
    m, n_cells = routes.shape
    half = 0.5 * np.sqrt(3.0) * f
    count = np.zeros(n_cells + 1, dtype=np.int64)
    keep = np.zeros((m, n_cells), dtype=np.bool_)
    for c in range(m):
        for u in range(n_cells):
            route = routes[c, u] * f
            if not np.isfinite(route):
                continue
            dx = (where[u, 0] + 0.5) * f - 0.5 - centre[c, 0]
            dy = (where[u, 1] + 0.5) * f - 0.5 - centre[c, 1]
            dz = (where[u, 2] + 0.5) * f - 0.5 - centre[c, 2]
            if (route - slack) / ratio > np.sqrt(dx * dx + dy * dy + dz * dz) - radius[c] - half:
                keep[c, u] = True
                count[u + 1] += 1
    start = np.cumsum(count)
    clusters = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for c in range(m):
        for u in range(n_cells):
            if keep[c, u]:
                clusters[fill[u]] = c
                fill[u] += 1
    return start, clusters


@numba.njit(cache=True, nogil=True, inline="always")
def _far_profile(far: NDArray[np.float64], ch: int, r: float, steps: float) -> float:
    x = r * steps
    i = min(int(x), far.shape[1] - 2)
    t = x - i
    return (1.0 - t) * far[ch, i] + t * far[ch, i + 1]


@numba.njit(cache=True, nogil=True, parallel=True)
def correct_sum(voxel_ijk: NDArray[np.float64], voxel_cell: NDArray[np.int64], routes: NDArray[np.float32],
                cell_start: NDArray[np.int64], cell_clusters: NDArray[np.int64],
                f: float, slack: float, ratio: float, start: NDArray[np.int64], order: NDArray[np.int64],
                centre: NDArray[np.float64], radius: NDArray[np.float64], cluster_flux: NDArray[np.float64],
                seed_ijk: NDArray[np.int64], flux: NDArray[np.float64], near: NDArray[np.float64],
                far: NDArray[np.float64], steps: float, far_radii: float, change: NDArray[np.float64],
                routed: NDArray[np.float64], cut: NDArray[np.bool_]) -> None:
    """Add (1)'s terms to ``change`` and the routed light to ``routed``; ``cut`` where a voxel had a term."""
    n_channels = near.shape[0]
    n = voxel_ijk.shape[0]
    for p in numba.prange(n):
        x, y, z = voxel_ijk[p, 0], voxel_ijk[p, 1], voxel_ijk[p, 2]
        cell = voxel_cell[p]
        if cell < 0:
            continue  # an empty voxel (none of the model's): no route reaches it
        straight = np.zeros(n_channels)
        for t in range(cell_start[cell], cell_start[cell + 1]):
            c = cell_clusters[t]
            route = routes[c, cell] * f
            length = (route - slack) / ratio
            dx, dy, dz = x - centre[c, 0], y - centre[c, 1], z - centre[c, 2]
            r_centre = np.sqrt(dx * dx + dy * dy + dz * dz)
            if length <= r_centre - radius[c]:
                continue  # no seed of this cluster is nearer than its route: the straight line stands
            cut[p] = True
            if r_centre > far_radii * radius[c] and r_centre > 0.0:
                if length > r_centre:
                    for ch in range(n_channels):
                        now = cluster_flux[c] * _far_profile(far, ch, length, steps)
                        change[ch, p] += now - cluster_flux[c] * _far_profile(far, ch, r_centre, steps)
                        routed[ch, p] += now
                continue
            # Each seed nearer than the route: its straight term out, and its flux at the route's length in.
            rerouted = 0.0
            straight[:] = 0.0
            reach = length * length
            for q in range(start[c], start[c + 1]):
                s = order[q]
                a, b, e = x - seed_ijk[s, 0], y - seed_ijk[s, 1], z - seed_ijk[s, 2]
                squared = a * a + b * b + e * e
                if squared >= reach:
                    continue
                rerouted += flux[s]
                if squared <= 9.0:
                    for ch in range(n_channels):
                        straight[ch] += flux[s] * near[ch, int(squared + 0.5)]
                else:
                    r = np.sqrt(squared)
                    for ch in range(n_channels):
                        straight[ch] += flux[s] * _far_profile(far, ch, r, steps)
            if rerouted > 0.0:
                for ch in range(n_channels):
                    now = rerouted * _far_profile(far, ch, length, steps)
                    change[ch, p] += now - straight[ch]
                    routed[ch, p] += now


def following_routes(seed_sum: Callable[..., NDArray[np.float64]], grid: RouteGrid
                     ) -> Callable[..., NDArray[np.float64]]:
    """``seed_sum`` (:func:`~sss_core.shading.seed_sum.dipole_seed_sum`'s signature) with (1)'s change added.

    For the seeds that light crossing the air brings (:func:`~sss_core.shading.between_parts.across_air`): they
    too light their part round its bends, not back across the air they came over.
    """

    def routed(shape: tuple[int, int, int], voxel_size: float, seed_index: NDArray[np.integer],
               flux: NDArray[np.floating], voxels: NDArray[np.integer], sigma_s_prime: NDArray[np.floating],
               sigma_a: NDArray[np.floating], *, A: float = 1.0) -> NDArray[np.float64]:
        summed = seed_sum(shape, voxel_size, seed_index, flux, voxels, sigma_s_prime, sigma_a, A=A)
        found = route_correction(grid, voxel_size, seed_index, flux, voxels, sigma_s_prime, sigma_a, A=A)
        if found is None:
            return summed
        change, brought, _ = found
        return np.maximum(summed + change, brought)

    return routed
