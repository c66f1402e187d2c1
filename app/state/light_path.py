"""The light-path explorer's model: the voxel a person picked and the path that brings it its light."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sss_core.geometry.voxelize import VoxelGrid
from sss_core.pipeline import SceneResult
from sss_core.solver.paths import trace_path


def nearest_occupied_voxel(grid: VoxelGrid, point: tuple[float, float, float] | NDArray[np.floating]) -> int:
    """C-order linear index of the occupied voxel whose centre is nearest to a point in mm.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.voxelize import VoxelGrid
    >>> from app.state.light_path import nearest_occupied_voxel
    >>> occupancy = np.zeros((4, 4, 4), bool)
    >>> occupancy[1, 1, 1] = occupancy[2, 2, 2] = True
    >>> grid = VoxelGrid(occupancy, np.zeros(3), 1.0)
    >>> int(np.ravel_multi_index((2, 2, 2), grid.shape)) == nearest_occupied_voxel(grid, (3.0, 3.0, 2.5))
    True
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    ijk = grid.voxel_of(p[None])[0]
    shape = np.asarray(grid.shape)
    # Search growing blocks around the containing voxel: a picked surface point is within a voxel or two of
    # an occupied centre, so this almost always ends at radius 1 without touching the whole grid.
    for radius in (1, 2, 4):
        lo = np.maximum(ijk - radius, 0)
        hi = np.minimum(ijk + radius + 1, shape)
        block = grid.occupancy[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        if block.any():
            local = np.argwhere(block) + lo
            centres = grid.origin + local * grid.voxel_size
            best = local[np.argmin(np.sum((centres - p) ** 2, axis=1))]
            # A voxel outside the block can only be nearer when the best one is further than the block's margin.
            if np.sqrt(np.sum((grid.origin + best * grid.voxel_size - p) ** 2)) <= radius * grid.voxel_size:
                return int(np.ravel_multi_index(tuple(best), grid.shape))
    index = np.flatnonzero(grid.occupancy)
    if len(index) == 0:
        raise ValueError("The grid has no occupied voxel to pick.")
    return int(index[np.argmin(np.sum((grid.centres(index) - p) ** 2, axis=1))])


@dataclass(frozen=True)
class LightPath:
    """One traced light path, from the picked voxel back to its seed.

    Parameters
    ----------
    voxels : numpy.ndarray
        ``(k,)`` linear voxel indices, the picked voxel first and the seed last.
    points : numpy.ndarray
        ``(k, 3)`` voxel centres in mm.
    optical_depth : numpy.ndarray
        ``(k,)`` D along the path for its channel.
    channel : int
    """

    voxels: NDArray[np.int64] = field(compare=False)
    points: NDArray[np.float64] = field(compare=False)
    optical_depth: NDArray[np.float64] = field(compare=False)
    channel: int

    @property
    def seed(self) -> int:
        """Linear index of the seed the path starts from."""
        return int(self.voxels[-1])

    @property
    def length_mm(self) -> float:
        """Geometric length of the polyline in mm."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


def light_path(result: SceneResult, voxel: int, channel: int) -> LightPath | None:
    """Trace the light path of a voxel in a result, or None when no light reaches it."""
    voxels = trace_path(result.paths, int(voxel), channel=int(channel))
    if len(voxels) == 0:
        return None
    # The channel-first array: reshaping the channel-last view would copy the whole field (90 ms at resolution 128).
    depth = result.paths.depth_by_channel[int(channel)].reshape(-1)[voxels]
    return LightPath(voxels, result.grid.centres(voxels), depth, int(channel))

