"""Exact multi-source shortest optical paths with numba-cuda: the brick relaxation of :mod:`sss_core.backends.gpu.kernels`.

The graph, its edge costs and the seeds' super-source edges are those of
:mod:`sss_core.solver.graph` and :func:`sss_core.solver.paths.solve_medium` for every
stencil (6, 18, 26, 98, 290, crossed-voxel rule included), all channels in
one pass. The result stays on the device: :class:`DeviceOpticalPaths` copies
D and the predecessors to the host only when something reads them (slices,
exports, a picked light path); shading reads them on the device.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.gpu.device import blocks_for, cuda_device, device_full, simulated, threads_per_block
from sss_core.errors import SSSInputError
from sss_core.solver.graph import edge_clearance, stencil
from sss_core.solver.paths import OpticalPaths, check_seeds

#: The solver's name in statistics and benchmarks.
ALGORITHM = "cuda-bricks"


def brick_side() -> int:
    """Voxels along a brick's side: 8 on a GPU (a block of 512 threads), 4 under the simulator (64 Python threads).

    Examples
    --------
    >>> from sss_core.backends.gpu.solver import brick_side
    >>> brick_side() in (4, 8)
    True
    """
    return 4 if simulated() else 8


#: Sweeps of its brick a block makes at most in one launch, per voxel of the brick's side; it stops earlier when
#: a sweep changes nothing, and a brick that hit the cap stays active, so the value trades launches against idle
#: blocks and never changes the result.
SWEEPS_PER_SIDE = 2


def _kernels() -> Any:
    from sss_core.backends.gpu import kernels

    return kernels


@dataclass(frozen=True, eq=False)
class DeviceMedium:
    """The graph and κ on the device, reusable across light changes (made by :func:`prepare_device_medium`)."""

    shape: tuple[int, int, int]
    n_channels: int
    neighbourhood: int
    #: Flat C-order uint8 occupancy on the host and the device.
    occupancy: NDArray[np.uint8]
    device_occupancy: Any
    #: ``(C, n)`` κ, or ``(C, 1)`` for a uniform material, float64 on the device.
    kappa: Any
    uniform: bool
    offsets: Any
    lengths: Any
    crossed_start: Any
    crossed: Any
    #: Voxels along a brick's side, bricks a stencil edge reaches across, bricks per axis, and 1 per brick
    #: holding an occupied voxel.
    side: int
    reach: int
    bricks: tuple[int, int, int]
    brick_has_voxels: Any


def prepare_device_medium(
    occupancy: NDArray[np.bool_], kappa: NDArray[np.floating], voxel_size: float, *, neighbourhood: int = 26,
    device_occupancy: Any = None,
) -> DeviceMedium:
    """Check a grid and κ (``(nx, ny, nz[, C])`` or ``(C,)`` uniform) and put them on the device.

    ``device_occupancy``, when given, is the grid's occupancy already on the
    device (``(nx, ny, nz)`` uint8, from :func:`sss_core.backends.gpu.geometry.voxelize_on_device`).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.solver import prepare_device_medium
    >>> occ = np.zeros((5, 4, 4), bool); occ[1:4, 1:3, 1:3] = True
    >>> medium = prepare_device_medium(occ, np.array([0.5, 1.0, 2.0]), 1.0)
    >>> medium.uniform, medium.n_channels, medium.shape
    (True, 3, (5, 4, 4))
    """
    cuda, kernels = cuda_device(), _kernels()
    occupancy = np.asarray(occupancy, dtype=bool)
    if occupancy.ndim != 3:
        raise SSSInputError(f"The occupancy grid must be 3-D; got shape {occupancy.shape}.")
    if occupancy[[0, -1]].any() or occupancy[:, [0, -1]].any() or occupancy[:, :, [0, -1]].any():
        raise SSSInputError("The occupancy grid must have an empty outer layer of voxels (padding).")
    if occupancy.size >= 2**31:
        raise SSSInputError(f"A grid of {occupancy.size} voxels is too large for the gpu backend's 32-bit indices.")
    values = np.asarray(kappa, dtype=np.float64)
    uniform = values.ndim == 1
    if values.ndim == 3:
        values = values[..., None]
    if not uniform and values.shape[:3] != occupancy.shape:
        raise SSSInputError(f"The kappa field {values.shape} does not match the grid {occupancy.shape}.")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise SSSInputError("The attenuation coefficient must be finite and non-negative everywhere.")
    if not np.isfinite(voxel_size) or voxel_size <= 0:
        raise SSSInputError(f"The voxel size must be positive; got {voxel_size}.")
    n_channels = int(values.shape[-1])
    channel_first = values.reshape(n_channels, 1) if uniform else np.moveaxis(values, -1, 0).reshape(n_channels, -1)
    offsets = stencil(neighbourhood)
    start, crossed = edge_clearance(neighbourhood)
    flat = np.ascontiguousarray(occupancy.reshape(-1)).view(np.uint8)
    side = brick_side()
    bricks = tuple(-(-n // side) for n in occupancy.shape)
    if device_occupancy is None:
        device_flat = cuda.to_device(flat)
    else:
        device_flat = device_occupancy.reshape(flat.size)
    has_voxels = device_full(int(np.prod(bricks)), 0, np.int32)
    threads = threads_per_block()
    kernels.mark_occupied_bricks[blocks_for(flat.size, threads), threads](
        device_flat, occupancy.shape[1], occupancy.shape[2], side, bricks[1], bricks[2], has_voxels)
    return DeviceMedium(
        (int(occupancy.shape[0]), int(occupancy.shape[1]), int(occupancy.shape[2])), n_channels, int(neighbourhood),
        flat, device_flat, cuda.to_device(np.ascontiguousarray(channel_first)), uniform,
        cuda.to_device(np.ascontiguousarray(offsets, dtype=np.int32)),
        cuda.to_device(voxel_size * np.linalg.norm(offsets, axis=1)),
        cuda.to_device(np.ascontiguousarray(start, dtype=np.int32)),
        cuda.to_device(np.ascontiguousarray(crossed, dtype=np.int32).reshape(-1, 3)),
        side, -(-int(np.abs(offsets).max()) // side), (int(bricks[0]), int(bricks[1]), int(bricks[2])), has_voxels,
    )


class DeviceOpticalPaths(OpticalPaths):
    """:class:`~sss_core.solver.paths.OpticalPaths` whose arrays stay on the device until read.

    ``device_depth`` ``(C, n)`` float64 and ``device_predecessor`` ``(C, n)``
    int32 are the solver's own arrays; ``depth_by_channel`` and
    ``predecessor_by_channel`` are host copies made on first use.
    """

    def __init__(self, depth: Any, predecessor: Any, shape: tuple[int, int, int], rounds: int) -> None:
        object.__setattr__(self, "device_depth", depth)
        object.__setattr__(self, "device_predecessor", predecessor)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "rounds", rounds)
        object.__setattr__(self, "algorithm", ALGORITHM)

    device_depth: Any
    device_predecessor: Any
    shape: tuple[int, int, int]
    #: Rounds of the active-brick loop the solve took.
    rounds: int

    def reached_at(self, voxels: NDArray[np.integer]) -> NDArray[np.bool_]:
        """``(C, len(voxels))`` whether light reaches each voxel (D finite), gathered on the device: no copy of D.

        :func:`sss_core.shading.spreading.spreading_depth` asks this instead of reading D.
        """
        cuda, kernels = cuda_device(), _kernels()
        picked = np.ascontiguousarray(voxels, dtype=np.int64).reshape(-1)
        n_channels = int(self.device_depth.shape[0])
        if len(picked) == 0:
            return np.zeros((n_channels, 0), dtype=bool)
        out = cuda.device_array((n_channels, len(picked)), dtype=np.uint8)
        threads = threads_per_block()
        kernels.gather_reached[blocks_for(len(picked), threads), threads](self.device_depth, cuda.to_device(picked),
                                                                          out)
        return np.asarray(out.copy_to_host(), dtype=bool)

    @property
    def seed_sum(self) -> Callable[..., NDArray[np.float64]]:
        """The spreading model's seed sum on the device (:func:`sss_core.backends.gpu.seed_sum.dipole_seed_sum_on_device`).

        :func:`sss_core.shading.spreading.spreading_depth` uses it for these paths, so
        a gpu result's spreading model runs on the device too.
        """
        from sss_core.backends.gpu.seed_sum import dipole_seed_sum_on_device

        return dipole_seed_sum_on_device

    @functools.cached_property
    def depth_by_channel(self) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` D on the host, copied on first use."""
        depth = self.device_depth.copy_to_host()
        return np.asarray(depth.reshape(depth.shape[0], *self.shape), dtype=np.float64)

    @functools.cached_property
    def predecessor_by_channel(self) -> NDArray[np.int32]:
        """``(C, nx, ny, nz)`` predecessors on the host, copied on first use."""
        pred = self.device_predecessor.copy_to_host()
        return np.asarray(pred.reshape(pred.shape[0], *self.shape), dtype=np.int32)


def _unique_seeds(medium: DeviceMedium, seed_index: NDArray[np.integer],
                  seed_depth: NDArray[np.floating]) -> tuple[NDArray[np.int32], NDArray[np.float64]]:
    """Checked seeds, one entry per voxel (the smallest depth per channel where a voxel is given twice)."""
    index, depth = check_seeds(medium.occupancy, medium.n_channels, seed_index, seed_depth)
    if np.all(index[1:] > index[:-1]):  # sorted and unique, as the seed stages give them
        return index.astype(np.int32), depth
    unique, inverse = np.unique(index, return_inverse=True)
    smallest = np.full((len(unique), medium.n_channels), np.inf)
    np.minimum.at(smallest, inverse, depth)
    return unique.astype(np.int32), smallest


def solve_on_device(medium: DeviceMedium, seed_index: NDArray[np.integer],
                    seed_depth: NDArray[np.floating], *, sweeps_per_side: int = SWEEPS_PER_SIDE) -> DeviceOpticalPaths:
    """Shortest optical paths from seeds through a device medium (see :mod:`sss_core.backends.gpu.kernels`).

    Parameters
    ----------
    medium : DeviceMedium
    seed_index : numpy.ndarray
        ``(k,)`` C-order linear indices of occupied seed voxels.
    seed_depth : numpy.ndarray
        ``(k,)`` or ``(k, C)`` −ln(E_s / I) of each seed.
    sweeps_per_side : int, default: :data:`SWEEPS_PER_SIDE`
        The cap on a block's sweeps of its brick in one launch, per voxel of
        the brick's side. Any value gives the same result; it only trades
        launches and reads from the device against idle sweeps.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.solver import prepare_device_medium, solve_on_device
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> medium = prepare_device_medium(occ, np.full((7, 3, 3, 1), 0.5), 2.0, neighbourhood=6)
    >>> paths = solve_on_device(medium, np.array([np.ravel_multi_index((1, 1, 1), occ.shape)]), np.array([0.0]))
    >>> paths.optical_depth[1:6, 1, 1, 0]
    array([0., 1., 2., 3., 4.])
    """
    cuda, kernels = cuda_device(), _kernels()
    if not isinstance(sweeps_per_side, int) or sweeps_per_side < 1:
        raise SSSInputError(f"sweeps_per_side must be a whole number of at least 1; got {sweeps_per_side!r}.")
    index, depth = _unique_seeds(medium, seed_index, seed_depth)
    side, (bx, by, bz) = medium.side, medium.bricks
    nx, ny, nz = medium.shape
    size, n_bricks = nx * ny * nz, bx * by * bz
    threads = threads_per_block()
    dist = device_full((medium.n_channels, size), np.inf, np.float64)
    pred = device_full((medium.n_channels, size), -1, np.int32)
    changed = device_full(n_bricks, 0, np.int32)
    active = cuda.device_array(n_bricks, dtype=np.int32)
    count = cuda.to_device(np.zeros(1, dtype=np.int32))
    if len(index):
        kernels.place_seeds[blocks_for(len(index), threads), threads](
            cuda.to_device(index), cuda.to_device(np.ascontiguousarray(depth)), ny, nz, side, by, bz, dist, changed)
    brick_blocks = blocks_for(n_bricks, threads)
    # Every round moves light across at least one brick; a label-correcting solve may need more rounds than the
    # grid's diameter in bricks where a cheaper path arrives late, but never more than the voxels' count.
    limit, rounds = max(size, 64), 0
    host_count = np.zeros(1, dtype=np.int32)
    while True:
        kernels.clear_int[1, 1](count)
        kernels.mark_next_bricks[brick_blocks, threads](changed, medium.brick_has_voxels, medium.reach, bx, by, bz,
                                                        active, count)
        kernels.clear_int[brick_blocks, threads](changed)
        count.copy_to_host(host_count)
        n_active = int(host_count[0])
        if n_active == 0:
            break
        rounds += 1
        if rounds > limit:
            raise RuntimeError("The brick relaxation did not converge; the solve is corrupt.")
        kernels.relax_active_bricks[n_active, side**3](
            active, side, sweeps_per_side * side, medium.device_occupancy, medium.kappa, int(medium.uniform),
            medium.offsets, medium.lengths, medium.crossed_start, medium.crossed, nx, ny, nz, by, bz, dist, pred,
            changed)
    return DeviceOpticalPaths(dist, pred, medium.shape, rounds)
