"""The ``gpu`` backend's stages (:class:`sss_core.backends.stages.Stages`): every one on the CUDA device, by numba-cuda.

The grid, the shadow map and D stay on the device between stages; what the
host gets each frame is the seeds and the per-vertex radiance. The material
and κ are made on the host (they change only with the mesh or the material)
and uploaded once by the medium stage. The gpu backend has one voxelizer (the
``scan`` one), so ``voxelize_method`` is for the cpu backend only.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from sss_core.backends.gpu.device import cuda_device
from sss_core.backends.gpu.geometry import (
    seeds_on_device,
    shadow_map_on_device,
    vertex_radiance_on_device,
    voxelize_on_device,
)
from sss_core.backends.gpu.memory import check_device_memory
from sss_core.backends.gpu.solver import prepare_device_medium, solve_on_device
from sss_core.backends.stages import Stages, _check_host_memory

_Result = TypeVar("_Result")


def _on_device(compute: Callable[..., _Result]) -> Callable[..., _Result]:
    """``compute``, then a wait for the device.

    Launches return at once; the wait keeps each stage's kernels in its own
    time instead of that of the next stage that reads a result back. (The
    window runs the pipeline on a worker thread: numba-cuda makes the
    device's primary context current on whichever thread launches.)
    """

    def run(*args: Any) -> _Result:
        cuda = cuda_device()
        out = compute(*args)
        cuda.synchronize()
        return out

    return run


def _check_memory(shape: tuple[int, int, int], resolution: int, heterogeneous: bool, map_side: int,
                  neighbourhood: int, triangles: int) -> None:
    _check_host_memory(shape, resolution, heterogeneous, map_side, neighbourhood, triangles)  # the host copies
    check_device_memory(shape, resolution=resolution, heterogeneous=heterogeneous, shadow_map_side=map_side,
                        triangles=triangles)


GPU_STAGES = Stages(
    name="gpu",
    voxelize=_on_device(lambda mesh, resolution, method, h: voxelize_on_device(mesh, resolution=resolution,
                                                                                voxel_size=h)),
    medium=_on_device(lambda grid, kappa, neighbourhood: prepare_device_medium(
        grid.occupancy, kappa, grid.voxel_size, neighbourhood=neighbourhood,
        device_occupancy=getattr(grid, "device_occupancy", None))),
    shadow=_on_device(lambda mesh, light, side: shadow_map_on_device(mesh, light, resolution=side)),
    seeds=_on_device(seeds_on_device),
    solve=_on_device(lambda medium, seeds: solve_on_device(medium, seeds.voxel_index, seeds.initial_depth)),
    vertex_radiance=_on_device(lambda grid, paths, rgb, sampler: vertex_radiance_on_device(
        grid, paths, rgb, sampler.points, sampler=sampler)),
    check_memory=_check_memory,
)
