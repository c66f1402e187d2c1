"""The crossed-voxel test every solver kernel makes before it reads a long edge's far end (numba, inline), and the
stencil's edges as the bucket kernels take them (:class:`Edges`).

An edge of the 98 or 290 stencil exists only where every voxel its segment
crosses is occupied (:func:`~sss_core.solver.graph.edge_clearance`). The
kernels mark empty voxels in their own arrays (a state or an owner) with their
own value, which they pass as ``empty``; inlined at a call with a constant,
the test compiles to the loads and comparisons alone.
"""

from __future__ import annotations

from typing import Any, NamedTuple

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


class Edges(NamedTuple):
    """The stencil's edges as the bucket kernels read them: one argument instead of five.

    numba passes a tuple of arrays as it passes the arrays (the bunny's solve
    took the same time within noise at 26 and 98 neighbours).
    ``steps`` ``(K,)`` linear offsets, ``lengths`` ``(K,)`` h · |o|, ``weights`` ``(K,)`` the edge weights of a
    homogeneous channel (zeros when κ varies), ``crossed_start`` ``(K + 1,)`` where each edge's crossed voxels start
    in the crossed steps, and ``unobstructed`` 1 per voxel from which no edge can be blocked (``(0,)`` when none
    can: :func:`~sss_core.solver.paths.unobstructed_voxels`). The crossed steps themselves stay a separate argument,
    None for 6, 18 and 26, so that numba compiles the test away.
    """

    steps: NDArray[np.int64]
    lengths: NDArray[np.float64]
    weights: NDArray[np.float64]
    crossed_start: NDArray[np.int64]
    unobstructed: NDArray[np.uint8]
