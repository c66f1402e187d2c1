"""The pipeline's stage functions per backend: the numba ones, or the numba-cuda ones of :mod:`sss_core.backends.gpu`.

:class:`~sss_core.pipeline.Pipeline` calls a stage through :func:`sss_core.backends.stages_for`,
so the two backends share one pipeline, one cache of stage results and one
result type; only what computes each stage differs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.memory import check_memory
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import VoxelGrid, VoxelizeMethod, solid_voxelize
from sss_core.lighting.light import Light, ShadowMap, render_shadow_map
from sss_core.lighting.seeds import Seeds, seeds_from_shadow_map
from sss_core.shading.radiance import VertexSampler, vertex_radiance
from sss_core.solver.paths import NumbaSolver, OpticalPaths


@dataclass(frozen=True)
class Stages:
    """What computes each stage: ``voxelize(mesh, resolution, method, voxel_size)``, ``medium(grid, kappa,
    neighbourhood)``, ``shadow(mesh, light, side)``, ``seeds(grid, map, light)``, ``solve(medium, seeds)``,
    ``vertex_radiance(grid, paths, rgb, sampler)`` (the vertices and where they read the grid:
    :class:`~sss_core.shading.radiance.VertexSampler`), and ``check_memory(shape, resolution, heterogeneous,
    map_side, neighbourhood, triangles)``, which refuses a scene that will not fit."""

    name: str
    voxelize: Callable[[Mesh, int, VoxelizeMethod, float | None], VoxelGrid]
    medium: Callable[[VoxelGrid, NDArray[np.float64], int], Any]
    shadow: Callable[[Mesh, Light, int], ShadowMap]
    seeds: Callable[[VoxelGrid, ShadowMap, Light], Seeds]
    solve: Callable[[Any, Seeds], OpticalPaths]
    vertex_radiance: Callable[[VoxelGrid, OpticalPaths, NDArray[np.float64], VertexSampler], NDArray[np.float64]]
    check_memory: Callable[[tuple[int, int, int], int, bool, int, int, int], None]


def _check_host_memory(shape: tuple[int, int, int], resolution: int, heterogeneous: bool, map_side: int,
                       neighbourhood: int, triangles: int) -> None:
    check_memory(shape, resolution=resolution, heterogeneous=heterogeneous, shadow_map_side=map_side,
                 neighbourhood=neighbourhood)


#: The CPU's :class:`~sss_core.solver.paths.Solver`: which of its algorithms runs is chosen inside it, in one place
#: (:func:`~sss_core.solver.choice.choose_algorithm`).
CPU_SOLVER = NumbaSolver()


CPU_STAGES = Stages(
    name="cpu",
    voxelize=lambda mesh, resolution, method, h: solid_voxelize(mesh, resolution=resolution, method=method,
                                                                voxel_size=h),
    medium=lambda grid, kappa, neighbourhood: CPU_SOLVER.prepare(grid.occupancy, kappa, grid.voxel_size,
                                                                 neighbourhood=neighbourhood),
    # check_and_repair gives a closed, outward-oriented surface, so culling back faces leaves the map unchanged.
    shadow=lambda mesh, light, side: render_shadow_map(mesh, light, resolution=side, cull_back_faces=True),
    seeds=seeds_from_shadow_map,
    solve=lambda medium, seeds: CPU_SOLVER.solve(medium, seeds.voxel_index, seeds.initial_depth),
    vertex_radiance=lambda grid, paths, rgb, sampler: vertex_radiance(grid, paths.depth_by_channel, rgb, sampler.points,
                                                                      sampler=sampler),
    check_memory=_check_host_memory,
)

