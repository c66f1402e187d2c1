"""The seeds a reflective shadow map gives: lit surface voxels and their irradiance.

Every hit with N·L > 0 falls in a voxel; when that voxel is empty (the
surface passes between voxel centres) the occupied voxel of the surrounding
3×3×3 block whose centre is nearest to the hit takes it. A seed's irradiance is

    E_s = I · mean over its hits of max(0, N·L)         (directional light)
    E_s = I · mean over its hits of max(0, N·L) / r²     (point light, r in mm)

The shadow-map pixels sample the surface evenly in the light's projected
area, so the mean over a voxel's hits is the projected-area-weighted mean
irradiance of the voxel's lit surface: a voxel grazed at the silhouette gets a
dim seed, a voxel facing the light a bright one, and the value changes smoothly
as the light moves.

A point light inside the object (in an occupied voxel) is a source within
the medium, not light arriving at its surface: its seed is the one voxel
that holds it, with E_s = I (D = 0 there), and :func:`seeds_at_light` gives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.lighting.light import Light, ShadowMap


@dataclass(frozen=True, eq=False)
class Seeds:
    """Seed voxels and their initial values.

    Parameters
    ----------
    voxel_index : numpy.ndarray
        ``(k,)`` int64 C-order linear indices into the grid, sorted, unique.
    factor : numpy.ndarray
        ``(k,)`` E_s / I, the part of the light each seed receives.
    irradiance : numpy.ndarray
        ``(k, 3)`` E_s per channel.
    hits : numpy.ndarray
        ``(k,)`` number of shadow-map hits the seed combines.
    """

    voxel_index: NDArray[np.int64]
    factor: NDArray[np.float64]
    irradiance: NDArray[np.float64]
    hits: NDArray[np.int64]

    @property
    def initial_depth(self) -> NDArray[np.float64]:
        """−ln(E_s / I) per seed, the weight of its edge from the virtual super-source."""
        return -np.log(self.factor) + 0.0  # + 0.0: a seed with E_s = I starts at 0, not -0

    def __len__(self) -> int:
        return int(len(self.voxel_index))


@numba.njit(cache=True, nogil=True, inline="always")
def _slot_of(keys: NDArray[np.int64], shift: int, linear: int) -> int:
    """The slot holding ``linear`` in the open-addressing table of 2**(64 - shift) slots, or the empty one for it.

    Fibonacci hashing: the top bits of linear · 2⁶⁴/φ, which depend on every
    bit of the index, so voxels a row or a slice apart do not collide.
    """
    mask = np.int64(keys.shape[0] - 1)
    product = np.uint64(linear) * np.uint64(0x9E3779B97F4A7C15)
    slot = np.int64(product >> np.uint64(shift)) & mask
    while keys[slot] != linear and keys[slot] != -1:
        slot = (slot + np.int64(1)) & mask
    return int(slot)


@numba.njit(cache=True, nogil=True, inline="always")
def _nearest_occupied(
    occupied: NDArray[np.bool_], i: int, j: int, k: int, fx: float, fy: float, fz: float, row: int, layer: int
) -> tuple[int, int, int]:
    """The occupied voxel of the 3×3×3 block around (i, j, k) whose centre is nearest to (fx, fy, fz).

    ``occupied`` is the flat C-order occupancy, ``row`` and ``layer`` its
    strides along j and i (read with unsigned indices: no wrap-around test).

    Ties go to the first in (di, dj, dk) order; (-1, -1, -1) when the block is
    empty. The point lies in voxel (i, j, k), so a neighbour on the far side of
    any axis is at least 1 voxel away: when one of the 7 on the point's side
    is nearer than that, it is the answer and the other 19 need no look
    (the same voxel, ties included, as the full scan, which runs otherwise).
    """
    best = np.inf
    bi, bj, bk = -1, -1, -1
    si = 1 if fx >= i else -1
    sj = 1 if fy >= j else -1
    sk = 1 if fz >= k else -1
    centre = i * layer + j * row + k
    for di in range(-1, 2):
        if di == -si:
            continue
        for dj in range(-1, 2):
            if dj == -sj:
                continue
            for dk in range(-1, 2):
                if dk == -sk:
                    continue
                if occupied[np.uint64(centre + di * layer + dj * row + dk)]:
                    d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                    if d2 < best:
                        best, bi, bj, bk = d2, i + di, j + dj, k + dk
    if best < 1.0:
        return bi, bj, bk
    best = np.inf
    bi, bj, bk = -1, -1, -1
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                if occupied[np.uint64(centre + di * layer + dj * row + dk)]:
                    d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                    if d2 < best:
                        best, bi, bj, bk = d2, i + di, j + dj, k + dk
    return bi, bj, bk


@numba.njit(cache=True, nogil=True)
def _bin_hits(
    data: NDArray[np.float32],
    start: int,
    point_light: bool,
    eye: NDArray[np.float64],
    occupancy: NDArray[np.bool_],
    origin: NDArray[np.float64],
    voxel_size: float,
    keys: NDArray[np.int64],
    shift: int,
    weight_sum: NDArray[np.float64],
    hit_count: NDArray[np.int64],
    used: int,
) -> tuple[int, int, int]:
    """Sum lit pixels' weights into their voxels (or the nearest occupied one of the 3×3×3 block).

    A pass over the shadow map ``(H, W, 4)`` in row order from flat pixel
    ``start``. The weight is N·L, divided by the squared distance (mm²) to
    ``eye`` for a point light. Voxels live in an open-addressing hash table
    (``keys``: C-order linear index or -1; :func:`_slot_of`) holding ``used``
    of its slots, so memory and time follow the seeds, not the grid (a dense
    grid-sized accumulator is 16 bytes a voxel, 275 MB at R = 256). The pass
    stops before a pixel that would fill the table past half, for the caller
    to grow it and go on.

    Returns the flat pixel to resume from (H·W when done), the slots used and
    the hits dropped (a feature thinner than the grid resolves).
    """
    nx, ny, nz = occupancy.shape
    occupied = occupancy.reshape(-1)
    pixels = data.reshape(-1)  # (H·W·4,): read with unsigned indices, so numba tests no index for wrap-around
    height, width = data.shape[0], data.shape[1]
    capacity = keys.shape[0]
    dropped = 0
    # Neighbouring pixels mostly land in the same voxel: remember the last one's slot.
    last_linear, last_slot = -1, np.uint64(0)
    for pixel in range(start, height * width):
        at = np.uint64(4 * pixel)
        n_dot_l = pixels[at + np.uint64(3)]
        if not n_dot_l > 0.0:
            continue
        x, y, z = float(pixels[at]), float(pixels[at + np.uint64(1)]), float(pixels[at + np.uint64(2)])
        weight = float(n_dot_l)
        if point_light:
            weight = weight / ((x - eye[0]) ** 2 + (y - eye[1]) ** 2 + (z - eye[2]) ** 2)
        fx = (x - origin[0]) / voxel_size
        fy = (y - origin[1]) / voxel_size
        fz = (z - origin[2]) / voxel_size
        i = min(max(int(np.floor(fx + 0.5)), 1), nx - 2)
        j = min(max(int(np.floor(fy + 0.5)), 1), ny - 2)
        k = min(max(int(np.floor(fz + 0.5)), 1), nz - 2)
        linear = (i * ny + j) * nz + k
        if not occupied[np.uint64(linear)]:
            i, j, k = _nearest_occupied(occupied, i, j, k, fx, fy, fz, nz, ny * nz)
            if i < 0:
                dropped += 1
                continue
            linear = (i * ny + j) * nz + k
        if linear == last_linear:
            weight_sum[last_slot] += weight
            hit_count[last_slot] += 1
            continue
        slot = np.uint64(_slot_of(keys, shift, linear))
        if keys[slot] == -1:
            if 2 * (used + 1) > capacity:
                return pixel, used, dropped
            keys[slot] = linear
            used += 1
        weight_sum[slot] += weight
        hit_count[slot] += 1
        last_linear, last_slot = linear, slot
    return height * width, used, dropped


@numba.njit(cache=True, nogil=True)
def _grown_table(
    keys: NDArray[np.int64], shift: int, weight_sum: NDArray[np.float64], hit_count: NDArray[np.int64]
) -> tuple[NDArray[np.int64], int, NDArray[np.float64], NDArray[np.int64]]:
    """The hash table with twice the slots, every entry moved over."""
    new_keys = np.full(2 * keys.shape[0], -1, dtype=np.int64)
    new_sum = np.zeros(2 * keys.shape[0])
    new_count = np.zeros(2 * keys.shape[0], dtype=np.int64)
    for old in range(keys.shape[0]):
        if keys[old] != -1:
            slot = _slot_of(new_keys, shift - 1, keys[old])
            new_keys[slot] = keys[old]
            new_sum[slot] = weight_sum[old]
            new_count[slot] = hit_count[old]
    return new_keys, shift - 1, new_sum, new_count


def seeds_from_shadow_map(grid: VoxelGrid, shadow_map: ShadowMap, light: Light) -> Seeds:
    """Seed voxels and their irradiance from a reflective shadow map (see the module doc).

    ``light`` gives the intensity and colour; its geometry must be the one
    the map was traced from.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, render_shadow_map
    >>> from sss_core.lighting.seeds import seeds_from_shadow_map
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> from sss_core.geometry.voxelize import solid_voxelize
    >>> mesh = scale_to_mm(load_sphere(), size_mm=20)
    >>> light = Light(direction=(0, 0, 1))
    >>> seeds = seeds_from_shadow_map(solid_voxelize(mesh, resolution=16), render_shadow_map(mesh, light), light)
    >>> bool(len(seeds) > 0 and (seeds.factor <= 1).all())
    True
    """
    shadow_map.frame.check_light(light)
    data = np.ascontiguousarray(shadow_map.data, dtype=np.float32)
    eye = np.asarray(shadow_map.frame.eye, dtype=np.float64)
    origin = np.asarray(grid.origin, dtype=np.float64)
    # Room for a seed per 16 pixels at the start (about one per 6 lit pixels at 3 pixels per voxel, and under half
    # the map is lit); the table doubles when needed, so this only saves clearing and scanning unused slots.
    bits = max(int(data.shape[0] * data.shape[1] // 16).bit_length(), 10)
    keys, shift = np.full(1 << bits, -1, dtype=np.int64), 64 - bits
    weight_sum, hit_count = np.zeros(1 << bits), np.zeros(1 << bits, dtype=np.int64)
    pixel, used = 0, 0
    occupancy = np.ascontiguousarray(grid.occupancy)
    while True:
        pixel, used, _ = _bin_hits(data, pixel, light.kind == "point", eye, occupancy, origin,
                                   float(grid.voxel_size), keys, shift, weight_sum, hit_count, used)
        if pixel == data.shape[0] * data.shape[1]:
            break
        keys, shift, weight_sum, hit_count = _grown_table(keys, shift, weight_sum, hit_count)
    filled = np.flatnonzero(keys >= 0)
    filled = filled[np.argsort(keys[filled])]
    voxel_index, hits = keys[filled], hit_count[filled]
    factor = weight_sum[filled] / hits
    return Seeds(voxel_index, factor, factor[:, None] * light.rgb_intensity, hits)


def light_voxel(grid: VoxelGrid, light: Light) -> int | None:
    """The occupied voxel holding a point light (its C-order index), or None for a directional light or one outside.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> from sss_core.lighting.seeds import light_voxel
    >>> from sss_core.geometry.voxelize import solid_voxelize
    >>> grid = solid_voxelize(scale_to_mm(load_sphere(), size_mm=20), resolution=12)
    >>> light_voxel(grid, Light(kind="point", position=(0, 0, 0))) is not None
    True
    >>> light_voxel(grid, Light(kind="point", position=(0, 0, 40))) is None
    True
    """
    if light.kind != "point":
        return None
    position = np.asarray(light.position, dtype=np.float64)
    local = (position - grid.origin) / grid.voxel_size
    if np.any(local < -0.5) or np.any(local > np.asarray(grid.shape) - 0.5):
        return None
    i, j, k = (int(x) for x in grid.voxel_of(position[None, :])[0])
    if not grid.occupancy[i, j, k]:
        return None
    return int(np.ravel_multi_index((i, j, k), grid.shape))


def seeds_at_light(grid: VoxelGrid, light: Light) -> Seeds:
    """The seed of a point light inside the object: the voxel holding it, with E_s = I (see the module doc)."""
    voxel = light_voxel(grid, light)
    if voxel is None:
        raise SSSInputError("The point light is not inside the object, so it has no seed of its own; "
                            "trace a shadow map for it instead.")
    factor = np.ones(1)
    return Seeds(np.array([voxel], dtype=np.int64), factor, factor[:, None] * light.rgb_intensity,
                 np.ones(1, dtype=np.int64))
