"""Trace a light path back to its seed
===================================

Find the most contributing light path into a voxel and print where it comes from.

The solver keeps a predecessor per voxel and channel, so the path of any voxel
can be followed back to the seed (the lit surface point) it starts from.
"""

from __future__ import annotations

import numpy as np

from sss_core import Light, Pipeline, SceneSettings, trace_path

result = Pipeline().update(SceneSettings(model="sphere", size_mm=20.0, resolution=24, material="skin1",
                                         light=Light(direction=(1.0, 0.0, 0.0)), shadow_map_resolution=128))
grid = result.grid
# The occupied voxel farthest from the light (smallest x).
occupied = np.flatnonzero(grid.occupancy)
target = int(occupied[np.argmin(grid.centres(occupied)[:, 0])])
for channel, colour in enumerate("RGB"):
    path = trace_path(result.paths, target, channel=channel)
    start, seed = grid.centres(path[[0, -1]])
    depth = result.paths.optical_depth.reshape(-1, 3)[target, channel]
    print(f"{colour}: {len(path)} voxels from seed at {np.round(seed, 1)} mm to {np.round(start, 1)} mm, "
          f"optical depth {depth:.2f}, radiance {np.exp(-depth):.2e}")
    assert path[-1] in set(result.seeds.voxel_index.tolist())
