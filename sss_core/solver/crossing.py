"""The crossed-voxel test every solver kernel makes before it reads a long edge's far end (numba, inline).

An edge of the 98 or 290 stencil exists only where every voxel its segment
crosses is occupied (:func:`~sss_core.solver.graph.edge_clearance`). The
kernels mark empty voxels in their own arrays (a state or an owner) with their
own value, which they pass as ``empty``; inlined at a call with a constant,
the test compiles to the loads and comparisons alone.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True, inline="always")
def crosses_empty(marks: NDArray[np.uint8], p: np.int64, k: int | np.int64, crossed_start: NDArray[np.int64],
                  crossed_steps: NDArray[np.int64], empty: int | np.integer[Any]) -> bool:
    """Whether edge k from voxel p crosses a voxel whose mark is ``empty``.

    The crossed voxels lead from p to the far end in steps of at most one per
    axis, so once they are all occupied the far end lies inside the padded
    grid and may be read.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.crossing import crosses_empty
    >>> marks = np.array([0, 1, 0, 1], np.uint8)  # 0 marks an empty voxel here
    >>> start, steps = np.array([0, 1, 2]), np.array([1, 2])  # edge 0 crosses p + 1, edge 1 p + 2
    >>> bool(crosses_empty(marks, 0, 0, start, steps, 0)), bool(crosses_empty(marks, 0, 1, start, steps, 0))
    (False, True)
    """
    for j in range(crossed_start[k], crossed_start[k + 1]):
        if marks[p + crossed_steps[j]] == empty:
            return True
    return False
