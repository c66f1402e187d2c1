"""The spreading model's seed sum (:func:`sss_core.shading.seed_sum.dipole_seed_sum`) with numba-cuda.

The same plan (:func:`sss_core.shading.seed_sum.sum_plan`: the near table and the
Gaussians' widths, weights and pyramid levels), the same three parts and
the same order of operations per value: the near table added seed by seed
(atomic sums, so in no fixed order), the flux splatted on each level's grid
(atomic sums), blurred by three 1-D passes (one thread per node, the taps in
the numba kernel's order), weighted into the level's channels, carried down
the pyramid and read at the voxels trilinearly. Only the seeds, the shaded
voxels and the plan go to the device; the pyramid's grids live there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.gpu.device import blocks_for, cuda_device, device_full, threads_per_block
from sss_core.shading.seed_sum import sum_plan


def _kernels() -> Any:
    from sss_core.backends.gpu import seed_sum_kernels

    return seed_sum_kernels


def dipole_seed_sum_on_device(
    shape: tuple[int, int, int],
    voxel_size: float,
    seed_index: NDArray[np.integer],
    flux: NDArray[np.floating],
    voxels: NDArray[np.integer],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
) -> NDArray[np.float64]:
    """M of :func:`sss_core.shading.seed_sum.dipole_seed_sum`, ``(C, len(voxels))``, computed on the device.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.seed_sum import dipole_seed_sum_on_device
    >>> m = dipole_seed_sum_on_device((9, 9, 9), 0.5, np.array([364]), np.array([1.0]), np.array([364, 368]),
    ...                               np.array([2.19]), np.array([0.0021]))
    >>> m.shape, bool(m[0, 0] > m[0, 1] > 0)
    ((1, 2), True)
    """
    cuda, kernels = cuda_device(), _kernels()
    h = float(voxel_size)
    voxels = np.asarray(voxels, dtype=np.int64).reshape(-1)
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    flux = np.ascontiguousarray(flux, dtype=np.float64).reshape(-1)
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64).reshape(-1)
    n_channels = len(sigma_s_prime)
    if len(seed_index) == 0 or len(voxels) == 0:
        return np.zeros((n_channels, len(voxels)))
    extent = h * float(np.sqrt(sum(n * n for n in shape)))
    plan = sum_plan(tuple(sigma_s_prime), tuple(np.asarray(sigma_a, dtype=np.float64).reshape(-1)), h, extent, A)
    threads = threads_per_block()
    position = np.full(shape, -1, dtype=np.int32)
    position.reshape(-1)[voxels] = np.arange(len(voxels), dtype=np.int32)
    seed_ijk = np.stack(np.unravel_index(seed_index, shape), axis=1).astype(np.int64)
    device_seeds, device_flux = cuda.to_device(np.ascontiguousarray(seed_ijk)), cuda.to_device(flux)
    out = device_full((n_channels, len(voxels)), 0.0, np.float64)
    kernels.near_sum[blocks_for(len(seed_ijk), threads), threads](
        device_seeds, device_flux, cuda.to_device(position), cuda.to_device(np.ascontiguousarray(plan.offsets)),
        cuda.to_device(np.ascontiguousarray(plan.table)), out)
    voxel_ijk = np.stack(np.unravel_index(voxels, shape), axis=1).astype(np.float64)
    finest = int(plan.levels.min())
    carried: Any = None
    for level in range(int(plan.levels.max()), finest - 1, -1):
        step = 2**level
        nodes = tuple(int(n) // step + 3 for n in shape)
        size = int(np.prod(nodes))
        channels = device_full((n_channels, *nodes), 0.0, np.float64)
        if carried is not None and level > finest:
            kernels.interpolate_nodes[blocks_for(size, threads), threads](carried, channels)
        elif carried is not None:
            points = cuda.to_device(np.ascontiguousarray(voxel_ijk / (2 * step) + 1.0))
            kernels.interpolate_points[blocks_for(len(voxels), threads), threads](carried, points, out)
        chosen = np.flatnonzero(plan.levels == level)
        if len(chosen):
            flux_grid = device_full(nodes, 0.0, np.float64)
            kernels.splat[blocks_for(len(seed_ijk), threads), threads](
                cuda.to_device(np.ascontiguousarray(seed_ijk / step + 1.0)), device_flux, flux_grid)
            first, second = cuda.device_array(nodes, dtype=np.float64), cuda.device_array(nodes, dtype=np.float64)
            widening = (step * h) ** 2 / 3.0 + sum((2**finer * h) ** 2 / 6.0 for finer in range(finest + 1, level))
            for i in chosen:
                width = float(plan.widths[i])
                blur = np.sqrt(width * width - widening)
                half = int(np.ceil(3.0 * blur / (step * h)))
                taps = cuda.to_device(np.exp(-(np.arange(-half, half + 1) * step * h) ** 2 / (2.0 * blur * blur))
                                      * (width / blur))
                blocks = blocks_for(size, threads)
                kernels.blur_axis[blocks, threads](flux_grid, first, taps, 0)
                kernels.blur_axis[blocks, threads](first, second, taps, 1)
                kernels.blur_axis[blocks, threads](second, first, taps, 2)
                kernels.accumulate[blocks, threads](first, cuda.to_device(np.ascontiguousarray(plan.weights[:, i])),
                                                    channels)
        carried = channels
    points = cuda.to_device(np.ascontiguousarray(voxel_ijk / 2**finest + 1.0))
    kernels.interpolate_points[blocks_for(len(voxels), threads), threads](carried, points, out)
    return np.asarray(out.copy_to_host(), dtype=np.float64)
