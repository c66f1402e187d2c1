"""Exact multi-source shortest optical paths on a Warp device: the brick relaxation of :mod:`sss_core.backends.gpu.kernels`.

The graph, its edge costs and the seeds' super-source edges are those of
:mod:`sss_core.solver.graph` and :func:`sss_core.solver.paths.solve_medium` for every
stencil (6, 18, 26, 98, 290, crossed-voxel rule included), all channels in
one pass. The result stays on the device: :class:`DeviceOpticalPaths` copies
D and the predecessors to the host only when something reads them (slices,
exports, a picked light path); shading reads them on the device.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.gpu.device import warp_device, warp_module
from sss_core.errors import SSSInputError
from sss_core.solver.graph import edge_clearance, stencil
from sss_core.solver.paths import OpticalPaths, check_seeds

#: The solver's name in statistics and benchmarks.
ALGORITHM = "warp-bricks"
#: Voxels along a brick's side (kernels.BRICK).
BRICK_SIDE = 8
#: Relaxation sweeps of the active bricks between two updates of the active set (each update reads one count
#: back from the device). On a GPU the threads of a sweep run side by side, so a front moves about one voxel a
#: sweep, and within a round it can cross the bricks next to those that changed: 8 sweeps carry it across one.
#: Warp's CPU device runs them in order (Gauss-Seidel), which moves it further, so 2 do there. (A guess for the
#: GPU until measured: scripts/device-check-gpu.sh times 2 to 16.)
SWEEPS_PER_ROUND = {"cuda": 8, "cpu": 2}


def _kernels() -> Any:
    from sss_core.backends.gpu import kernels

    return kernels


@dataclass(frozen=True, eq=False)
class DeviceMedium:
    """The graph and κ on a Warp device, reusable across light changes (made by :func:`prepare_device_medium`)."""

    shape: tuple[int, int, int]
    n_channels: int
    neighbourhood: int
    device: Any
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
    #: Bricks per axis, and 1 per brick holding an occupied voxel.
    bricks: tuple[int, int, int]
    brick_has_voxels: Any


def prepare_device_medium(
    occupancy: NDArray[np.bool_], kappa: NDArray[np.floating], voxel_size: float, *, neighbourhood: int = 26,
    device_occupancy: Any = None, device: str | None = None,
) -> DeviceMedium:
    """Check a grid and κ (``(nx, ny, nz[, C])`` or ``(C,)`` uniform) and put them on the Warp device.

    ``device_occupancy``, when given, is the grid's occupancy already on the
    device (``(nx, ny, nz)`` uint8, from :func:`sss_core.backends.gpu.geometry.voxelize_on_device`). ``device`` names
    a Warp device (``"cpu"``: Warp's CPU device); by default the ``gpu`` backend's
    (:func:`~sss_core.backends.gpu.device.warp_device`).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.solver import prepare_device_medium
    >>> occ = np.zeros((5, 4, 4), bool); occ[1:4, 1:3, 1:3] = True
    >>> medium = prepare_device_medium(occ, np.array([0.5, 1.0, 2.0]), 1.0, device="cpu")  # no GPU needed
    >>> medium.bricks, medium.uniform
    ((1, 1, 1), True)
    """
    wp = warp_module()
    device = warp_device(device)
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
    bricks = tuple(-(-n // BRICK_SIDE) for n in occupancy.shape)
    if device_occupancy is None:
        device_occupancy = wp.array(flat, dtype=wp.uint8, device=device)
    else:
        device_occupancy = device_occupancy.flatten()
    has_voxels = wp.zeros(int(np.prod(bricks)), dtype=wp.int32, device=device)
    wp.launch(_kernels().mark_occupied_bricks, dim=flat.size, device=device,
              inputs=[device_occupancy, occupancy.shape[1], occupancy.shape[2], bricks[1], bricks[2], has_voxels])
    return DeviceMedium(
        tuple(int(n) for n in occupancy.shape), n_channels, int(neighbourhood), device, flat, device_occupancy,  # type: ignore[arg-type]
        wp.array(np.ascontiguousarray(channel_first), dtype=wp.float64, device=device), uniform,
        wp.array(offsets.astype(np.int32), dtype=wp.vec3i, device=device),
        wp.array(voxel_size * np.linalg.norm(offsets, axis=1), dtype=wp.float64, device=device),
        wp.array(start.astype(np.int32), dtype=wp.int32, device=device),
        wp.array(crossed.astype(np.int32).reshape(-1, 3), dtype=wp.vec3i, device=device),
        bricks, has_voxels,
    )


class DeviceOpticalPaths(OpticalPaths):
    """:class:`~sss_core.solver.paths.OpticalPaths` whose arrays stay on the Warp device until read.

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

    @functools.cached_property
    def depth_by_channel(self) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` D on the host, copied on first use."""
        depth = self.device_depth.numpy()
        return np.asarray(depth.reshape(depth.shape[0], *self.shape), dtype=np.float64)

    @functools.cached_property
    def predecessor_by_channel(self) -> NDArray[np.int32]:
        """``(C, nx, ny, nz)`` predecessors on the host, copied on first use."""
        pred = self.device_predecessor.numpy()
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
                    seed_depth: NDArray[np.floating], *, sweeps_per_round: int | None = None) -> DeviceOpticalPaths:
    """Shortest optical paths from seeds through a device medium (see :mod:`sss_core.backends.gpu.kernels`).

    Parameters
    ----------
    medium : DeviceMedium
    seed_index : numpy.ndarray
        ``(k,)`` C-order linear indices of occupied seed voxels.
    seed_depth : numpy.ndarray
        ``(k,)`` or ``(k, C)`` −ln(E_s / I) of each seed.
    sweeps_per_round : int, optional
        Relaxations of the active bricks between updates of the active set;
        default :data:`SWEEPS_PER_ROUND` for the device. Any value gives the
        same result; it only trades work against reads from the device.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.solver import prepare_device_medium, solve_on_device
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> medium = prepare_device_medium(occ, np.full((7, 3, 3, 1), 0.5), 2.0, neighbourhood=6, device="cpu")
    >>> paths = solve_on_device(medium, np.array([np.ravel_multi_index((1, 1, 1), occ.shape)]), np.array([0.0]))
    >>> paths.optical_depth[1:6, 1, 1, 0]
    array([0., 1., 2., 3., 4.])
    """
    wp, kernels = warp_module(), _kernels()
    sweeps = SWEEPS_PER_ROUND["cuda" if medium.device.is_cuda else "cpu"] if sweeps_per_round is None else sweeps_per_round
    if not isinstance(sweeps, int) or sweeps < 1:
        raise SSSInputError(f"sweeps_per_round must be a whole number of at least 1; got {sweeps!r}.")
    index, depth = _unique_seeds(medium, seed_index, seed_depth)
    device, (_, by, bz) = medium.device, medium.bricks
    nx, ny, nz = medium.shape
    size, n_bricks = nx * ny * nz, int(np.prod(medium.bricks))
    dist = wp.full((medium.n_channels, size), value=np.inf, dtype=wp.float64, device=device)
    pred = wp.full((medium.n_channels, size), value=-1, dtype=wp.int32, device=device)
    changed = wp.zeros(n_bricks, dtype=wp.int32, device=device)
    flags = wp.zeros(n_bricks, dtype=wp.int32, device=device)
    positions = wp.zeros(n_bricks, dtype=wp.int32, device=device)
    active = wp.zeros(n_bricks, dtype=wp.int32, device=device)
    count = wp.zeros(1, dtype=wp.int32, device=device)
    if len(index):
        wp.launch(kernels.place_seeds, dim=len(index), device=device,
                  inputs=[wp.array(index, dtype=wp.int32, device=device),
                          wp.array(np.ascontiguousarray(depth), dtype=wp.float64, device=device),
                          ny, nz, by, bz, dist, changed])
    relax_inputs = [medium.device_occupancy, medium.kappa, int(medium.uniform), medium.offsets, medium.lengths,
                    medium.crossed_start, medium.crossed, nx, ny, nz, by, bz, dist, pred, changed]
    # Every round moves light at least one voxel; a label-correcting solve may need more rounds than the
    # grid's diameter where a cheaper path arrives late, but never more than the voxels' count.
    limit, rounds = max(size, 64), 0
    while True:
        wp.launch(kernels.mark_next_bricks, dim=n_bricks, device=device,
                  inputs=[changed, medium.brick_has_voxels, *medium.bricks, flags])
        changed.zero_()
        wp.utils.array_scan(flags, positions, inclusive=False)
        wp.launch(kernels.gather_flagged, dim=n_bricks, device=device, inputs=[flags, positions, active, count])
        n_active = int(count.numpy()[0])
        if n_active == 0:
            break
        rounds += 1
        if rounds > limit:
            raise RuntimeError("The brick relaxation did not converge; the solve is corrupt.")
        for _ in range(sweeps):
            wp.launch(kernels.relax_active_bricks, dim=n_active * BRICK_SIDE**3, device=device,
                      inputs=[active, *relax_inputs])
    return DeviceOpticalPaths(dist, pred, medium.shape, rounds)
