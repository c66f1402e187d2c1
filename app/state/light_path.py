"""The light-path explorer's model: the voxel a person picked and the path that brings it its light."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sss_core.result import SceneResult
from sss_core.solver.paths import trace_path

# The picking rule lives in the core, where sss render --pick uses it too; re-exported for the window's callers.
from sss_core.solver.soft_voxels import nearest_occupied_voxel as nearest_occupied_voxel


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

