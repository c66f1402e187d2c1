"""What crosses between an object's separate parts: which voxels touch, and light across a narrow gap of air.

The spreading model (:mod:`sss_core.shading.spreading`) sums each seed's
light over the voxels around it. On a body of several parts a seed lights
only its own part (:func:`connected_parts`), and light that leaves one
part's face enters the face opposite across a narrow gap (:func:`across_air`),
to and fro: :func:`sum_by_parts` does both. Inside a part, light goes round
a bend through the medium (:mod:`~sss_core.shading.routes`), and a voxel whose
straight light that took a share of also takes what crosses its own part's
air. On a convex body of one part none of this changes anything, and the
straight-line sum is unchanged (issue 23, item 4; the figures against the
path tracer are on the model page).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from sss_core.shading.routes import following_routes, route_correction, route_grid
from sss_core.solver.graph import check_neighbourhood

#: Labels of the connected parts of recent grids, by a digest of their occupancy (labelling costs ~30 ms at R=128).
_PARTS: OrderedDict[tuple[bytes, int], NDArray[np.int32] | None] = OrderedDict()


def connected_parts(occupancy: NDArray[np.bool_], neighbourhood: int = 26) -> NDArray[np.int32] | None:
    """The occupied voxels' connected part, flat (1, 2, ...; 0 empty), or None when they are one part.

    Voxels touch as the stencil joins them: faces with 6 neighbours, faces
    and edges with 18, and faces, edges and corners with 26 or more (the
    longer edges of 98 and 290 never cross an empty voxel). Kept for the last
    few grids, so that a frame that moves only the light labels nothing.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.between_parts import connected_parts
    >>> grid = np.zeros((7, 3, 3), bool); grid[1:3, 1, 1] = grid[4:6, 1, 1] = True
    >>> labels = connected_parts(grid)
    >>> labels.reshape(grid.shape)[:, 1, 1].tolist()
    [0, 1, 1, 0, 2, 2, 0]
    >>> grid[3, 1, 1] = True
    >>> connected_parts(grid) is None
    True
    """
    occupancy = np.ascontiguousarray(occupancy, dtype=np.bool_)
    neighbourhood = check_neighbourhood(neighbourhood)
    key = (hashlib.blake2b(np.packbits(occupancy).tobytes() + repr(occupancy.shape).encode(), digest_size=16).digest(),
           neighbourhood)
    if key in _PARTS:
        _PARTS.move_to_end(key)
        return _PARTS[key]
    structure = ndimage.generate_binary_structure(3, {6: 1, 18: 2}.get(neighbourhood, 3))
    labels, count = ndimage.label(occupancy, structure=structure)
    found = np.asarray(labels, dtype=np.int32).reshape(-1) if count > 1 else None
    _PARTS[key] = found
    while len(_PARTS) > 3:
        _PARTS.popitem(last=False)
    return found


#: How far (voxels, along an axis through empty ones) a surface voxel looks for another part's face across air.
EXCHANGE_REACH = 16

#: A voxel that a route took this fraction of its straight light from also takes what crosses its own part's air.
CUT_LOSS = 0.05

#: How many times light crosses, each pass sending on what the last one brought; the passes after the last are
#: taken to fall off as the last two did (a geometric series). Measured on the gap at R=96 against the path
#: tracer: debiased rRMSE 0.331 with one pass, 0.308 two, 0.294 four, 0.289 eight (each pass costs a seed sum).
EXCHANGE_PASSES = 2


def facing_voxels(labels: NDArray[np.int32], occupancy: NDArray[np.bool_], voxels: NDArray[np.int64],
                  cut: NDArray[np.bool_] | None = None) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Positions in ``voxels`` of each voxel that faces another part across air, and of the voxel it faces.

    The pairs of :func:`facing_pairs` (along the six axes, through at most
    :data:`EXCHANGE_REACH` empty voxels), found once per grid and used by every
    pass of :func:`across_air`. A voxel marked in ``cut`` (one whose straight
    light from some seeds of its own part was taken out because their route
    goes round through the medium, :mod:`~sss_core.shading.routes`) also
    faces a voxel of its own part across the air.
    """
    position = np.full(occupancy.size, -1, dtype=np.int32)
    position[voxels] = np.arange(len(voxels), dtype=np.int32)
    own = np.zeros(len(voxels), dtype=np.bool_) if cut is None else np.ascontiguousarray(cut, dtype=np.bool_)
    several = len(np.unique(labels[voxels])) > 1
    walkers = np.arange(len(voxels), dtype=np.int64) if several else np.flatnonzero(own).astype(np.int64)
    return facing_pairs(np.ascontiguousarray(occupancy, dtype=np.bool_), labels, position, voxels, EXCHANGE_REACH,
                        own, walkers)


def across_air(
    summed: NDArray[np.float64],
    pairs: tuple[NDArray[np.int64], NDArray[np.int64]],
    labels: NDArray[np.int32],
    occupancy: NDArray[np.bool_],
    voxels: NDArray[np.int64],
    voxel_size: float,
    transmitted: float,
    seed_sum: Callable[..., NDArray[np.float64]],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
) -> NDArray[np.float64]:
    """``(C, len(voxels))`` the light that leaves one part's face and enters another's across a narrow gap of air.

    A shaded voxel v that sees, along one of the six axes and through at most
    :data:`EXCHANGE_REACH` empty voxels, a shaded voxel u of another part
    receives u's exitance as a new seed: F_t·M(u) leaves u's face of h², F_t of
    it enters v, and it spreads in v's part with the same profile as a lit
    seed's. ``summed`` is M at ``voxels`` of what crossed last (the lit seeds'
    sum for the first pass); :func:`sum_by_parts` runs
    :data:`EXCHANGE_PASSES` passes, each sending on what the last one brought,
    as light goes to and fro between the faces, and adds the rest of the series.
    ``pairs`` are :func:`facing_voxels`' receivers and senders. The channels share one sum of their mean flux, each scaled to its own total. Across a gap narrow beside
    the faces nearly all of a face's exitance lands on the face opposite; a
    wide gap's view factor is smaller and this overestimates it.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.seed_sum import dipole_seed_sum
    >>> from sss_core.shading.between_parts import across_air, connected_parts, facing_voxels
    >>> grid = np.zeros((9, 3, 3), bool); grid[1:4, 1, 1] = grid[5:8, 1, 1] = True  # two rods, one voxel apart
    >>> voxels = np.flatnonzero(grid.reshape(-1))
    >>> lit = np.where(voxels // 9 < 4, 1.0, 0.0)[None, :]  # M = 1 on the first rod, 0 on the second
    >>> labels = connected_parts(grid)
    >>> got = across_air(lit, facing_voxels(labels, grid, voxels), labels, grid, voxels, 1.0, 1.0, dipole_seed_sum,
    ...                  np.array([2.19]), np.array([0.0021]))
    >>> bool(np.all(got[0, voxels // 9 < 4] == 0)), bool(np.all(got[0, voxels // 9 > 4] > 0))
    (True, True)
    """
    out = np.zeros_like(summed)
    receiver, sender = pairs
    if len(receiver) == 0:
        return out
    shape = occupancy.shape
    h2 = float(voxel_size) ** 2
    part_of = labels[voxels[receiver]]
    for part in np.unique(part_of):
        mine = part_of == part
        lit = np.flatnonzero(labels[voxels] == part)
        seeds = voxels[receiver[mine]]
        flux = transmitted * transmitted * h2 * summed[:, sender[mine]]  # (C, k)
        # One sum for every channel, of the channels' mean flux, each channel's then scaled to its own total: the
        # exchanged light's colour is right in the whole, its pattern the mean channel's (a third of the cost).
        mean_flux = flux.mean(axis=0)
        scale = flux.sum(axis=1) / max(float(mean_flux.sum()), 1e-300)
        out[:, lit] += scale[:, None] * seed_sum(shape, voxel_size, seeds, mean_flux, voxels[lit], sigma_s_prime,
                                                 sigma_a, A=A)
    return out


def sum_by_parts(
    labels: NDArray[np.int32],
    occupancy: NDArray[np.bool_],
    seed_index: NDArray[np.int64],
    seed_flux: NDArray[np.float64],
    voxels: NDArray[np.int64],
    voxel_size: float,
    transmitted: float,
    seed_sum: Callable[..., NDArray[np.float64]],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
    routes: bool = True,
) -> NDArray[np.float64]:
    """``(C, len(voxels))`` the seeds' summed exitance when each part is lit by its own seeds and light crosses gaps.

    ``seed_flux`` is the flux entering at each seed (``(k,)``), ``sigma_s_prime``
    and ``sigma_a`` the ``(C,)`` coefficients of the one profile; ``seed_sum``
    is the model's sum (:func:`~sss_core.shading.seed_sum.dipole_seed_sum`).
    :data:`EXCHANGE_PASSES` passes of :func:`across_air` follow the lit
    parts' own sums, each sending on what the last one brought; the passes
    after the last are taken to fall off as the last two did, and added as
    the rest of that geometric series. With ``routes``, a lit seed's light
    inside its part goes round a bend through the medium instead of straight
    across the part's air (:func:`~sss_core.shading.routes.route_correction`),
    and a voxel it was taken from also takes what crosses that air from its
    own part's face opposite. ``labels`` may hold a single part (all 1).
    """
    summed = np.zeros((len(sigma_s_prime), len(voxels)))
    cut = np.zeros(len(voxels), dtype=np.bool_)
    seed_part, voxel_part = labels[seed_index], labels[voxels]
    grid = route_grid(occupancy) if routes else None
    for part in np.unique(seed_part):
        mine, lit = seed_part == part, np.flatnonzero(voxel_part == part)
        if len(lit):
            straight = seed_sum(occupancy.shape, voxel_size, seed_index[mine], seed_flux[mine], voxels[lit],
                                sigma_s_prime, sigma_a, A=A)
            found = None if grid is None else route_correction(grid, voxel_size, seed_index[mine], seed_flux[mine],
                                                               voxels[lit], sigma_s_prime, sigma_a, A=A)
            if found is None:
                summed[:, lit] = straight
                continue
            change, brought, _ = found  # the sum's own few per cent could take a voxel below what its routes bring
            summed[:, lit] = np.maximum(straight + change, brought)
            cut[lit] = summed[:, lit].sum(axis=0) < (1.0 - CUT_LOSS) * straight.sum(axis=0)
    if len(np.unique(voxel_part)) < 2 and not cut.any():
        return summed  # one part, and no voxel lost much to a route: nothing crosses any air
    crossing, passes = summed, []
    pairs = facing_voxels(labels, occupancy, voxels, cut)  # the same for every pass
    if grid is not None:
        seed_sum = following_routes(seed_sum, grid)
    for _ in range(EXCHANGE_PASSES):
        crossing = across_air(crossing, pairs, labels, occupancy, voxels, voxel_size, transmitted, seed_sum,
                              sigma_s_prime, sigma_a, A=A)
        passes.append(crossing)
    if len(passes) >= 2:  # the passes after the last fall off geometrically: add them as the last one's series
        ratio = passes[-1].sum(axis=1) / np.maximum(passes[-2].sum(axis=1), 1e-300)
        passes[-1] = passes[-1] / (1.0 - np.clip(ratio, 0.0, 0.9))[:, None]
    for crossed in passes:
        summed = summed + crossed
    return summed


@numba.njit(cache=True, nogil=True)
def facing_pairs(occupancy: NDArray[np.bool_], labels: NDArray[np.int32], position: NDArray[np.int32],
                 voxels: NDArray[np.int64], reach: int, own: NDArray[np.bool_], walkers: NDArray[np.int64]
                 ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Positions (in ``voxels``) of each voxel v and of the first voxel u of another part that v sees along an axis.

    From v (each of ``walkers``, positions in ``voxels``), each of the six axes is walked through empty voxels
    for at most ``reach`` of them; the first occupied voxel ends the walk, and is kept when it is shaded (in
    ``voxels``) and of another part, or of v's own part where ``own[v]``.
    """
    nx, ny, nz = occupancy.shape
    receiver = np.empty(6 * walkers.shape[0], dtype=np.int64)
    sender = np.empty(6 * walkers.shape[0], dtype=np.int64)
    count = 0
    for q in walkers:
        v = voxels[q]
        i, j, k = v // (ny * nz), (v // nz) % ny, v % nz
        for axis in range(3):
            for sign in (-1, 1):
                a, b, c = i, j, k
                for step in range(reach + 1):
                    if axis == 0:
                        a += sign
                    elif axis == 1:
                        b += sign
                    else:
                        c += sign
                    if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                        break
                    if occupancy[a, b, c]:
                        u = (a * ny + b) * nz + c
                        if step > 0 and (labels[u] != labels[v] or own[q]) and position[u] >= 0:
                            receiver[count] = q
                            sender[count] = position[u]
                            count += 1
                        break
    return receiver[:count].copy(), sender[:count].copy()
