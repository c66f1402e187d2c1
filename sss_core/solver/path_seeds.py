"""The seed each voxel's light path starts from, derived from the solver's predecessors.

The solver (:mod:`sss_core.solver.paths`) keeps, per channel, the predecessor of every
reached voxel on its shortest optical path; following predecessors from a voxel
ends at a seed, whose predecessor is -1. Here every voxel's seed is found at
once by pointer jumping: each voxel's pointer starts at its predecessor (a seed
points to itself) and is replaced by its pointer's pointer until nothing
changes. After k rounds a pointer has moved 2^k steps along its path, so a path
of L voxels needs about log2(L) rounds of whole-array gathers, and the solver is
not slowed to record it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sss_core.solver.paths import OpticalPaths


def path_seed_index(paths: OpticalPaths) -> NDArray[np.int64]:
    """``(C, nx, ny, nz)`` C-order linear index of the seed each voxel's path starts from; -1 where none.

    -1 marks empty and unreached voxels. A seed is its own seed. This equals
    the last voxel of :func:`sss_core.solver.paths.trace_path` for every voxel.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import shortest_optical_paths
    >>> from sss_core.solver.path_seeds import path_seed_index
    >>> occ = np.zeros((7, 3, 3), bool); occ[1:6, 1, 1] = True
    >>> seeds = np.ravel_multi_index(([1, 5], [1, 1], [1, 1]), occ.shape)
    >>> paths = shortest_optical_paths(occ, np.ones((7, 3, 3, 1)), 1.0, seeds, np.array([0.0, 0.5]))
    >>> [int(np.unravel_index(s, occ.shape)[0]) if s >= 0 else -1 for s in path_seed_index(paths)[0, :, 1, 1]]
    [-1, 1, 1, 1, 5, 5, -1]
    """
    n_channels = paths.predecessor_by_channel.shape[0]
    predecessor = paths.predecessor_by_channel.reshape(n_channels, -1)
    depth = paths.depth_by_channel.reshape(n_channels, -1)
    out = np.full(predecessor.shape, -1, dtype=np.int64)
    compact = np.full(predecessor.shape[1], -1, dtype=np.int32)
    for channel in range(n_channels):
        # Only the reached voxels, numbered 0..k-1 in int32: a third of the grid or less, in half the bytes.
        reached = np.flatnonzero(np.isfinite(depth[channel]))
        compact[reached] = np.arange(len(reached), dtype=np.int32)
        before = predecessor[channel, reached]
        pointer = np.where(before >= 0, compact[np.maximum(before, 0)], np.arange(len(reached), dtype=np.int32))
        # A path visits each voxel at most once, so more rounds than this mean the links form a cycle.
        for _ in range(int(np.ceil(np.log2(max(len(reached), 2)))) + 1):
            jumped = pointer[pointer]
            if np.array_equal(jumped, pointer):
                break
            pointer = jumped
        else:
            raise RuntimeError("The predecessor links form a cycle; the solve is corrupt.")
        out[channel, reached] = reached[pointer]
        compact[reached] = -1
    return out.reshape(paths.predecessor_by_channel.shape)
