"""The numba kernels of the ``spreading`` radiance model (:mod:`sss_core.spreading` holds the model and its derivation).

``surface_shell_kernel`` lists the voxels a surface vertex reads (the seed
sum's kernels are in :mod:`sss_core.seed_sum_kernels`).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def surface_shell_kernel(occupancy: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Linear indices of the occupied voxels with an empty one among their 26 neighbours."""
    nx, ny, nz = occupancy.shape
    found = np.empty(occupancy.size, dtype=np.int64)
    count = 0
    for i in range(1, nx - 1):
        for j in range(1, ny - 1):
            for k in range(1, nz - 1):
                if not occupancy[i, j, k]:
                    continue
                edge = False
                for a in range(i - 1, i + 2):
                    for b in range(j - 1, j + 2):
                        for c in range(k - 1, k + 2):
                            if not occupancy[a, b, c]:
                                edge = True
                if edge:
                    found[count] = (i * ny + j) * nz + k
                    count += 1
    return found[:count].copy()
