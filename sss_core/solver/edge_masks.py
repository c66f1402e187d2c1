"""Which edges out of a settled voxel would lower their far end's value, as a bit mask made without branches (numba).

The bucket kernels settle a voxel and test each of its K edges: does
``d + w_k`` undercut the far end's value? Which edges pass depends on where
the light front comes from, so a branch per test is mispredicted often; on
the bunny at resolution 128 (26 neighbours, one channel, one thread) that
cost about a fifth of the kernel. :func:`improving_edges` makes the K tests
first, into the bits of an integer, with comparisons and no branches; the
kernel then visits only the edges whose bit is set (:func:`lowest_bit`),
each one's relaxation unchanged. The values, the predecessors and the order
in which edges are relaxed are the same as testing edge by edge, since a
voxel's edges lead to K different voxels.

A mask holds :data:`CHUNK` edges; the 98 and 290 stencils take several.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numpy.typing import NDArray

from sss_core.solver.crossing import Edges

#: Edges in one mask: the bits of a uint64.
CHUNK = 64


@intrinsic
def _count_trailing_zeros(typingctx: Any, value: Any) -> Any:  # pragma: no cover - compiled by numba
    """LLVM's cttz on a uint64 (one instruction, tzcnt or bsf); the value must not be 0."""
    if value != types.uint64:
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        int64 = ir.IntType(64)
        function = builder.module.declare_intrinsic("llvm.cttz", [int64],
                                                     ir.FunctionType(int64, [int64, ir.IntType(1)]))
        return builder.call(function, [args[0], ir.Constant(ir.IntType(1), 1)])

    return types.uint64(types.uint64), codegen


@numba.njit(cache=True, nogil=True, inline="always")
def lowest_bit(mask: np.uint64) -> np.uint64:
    """The index of the lowest set bit of a non-zero mask.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.edge_masks import lowest_bit
    >>> int(lowest_bit(np.uint64(0b101000))), int(lowest_bit(np.uint64(1) << np.uint64(63)))
    (3, 63)
    """
    return _count_trailing_zeros(mask)  # type: ignore[call-arg]  # numba passes the typing context itself


@numba.njit(cache=True, nogil=True, inline="always")
def improving_edges(p: np.int64, d: float, kp: float, first: int | np.int64, stop: int | np.int64,
                    dist: NDArray[np.float64], kappa: NDArray[np.float64] | None, edges: Edges) -> np.uint64:
    """Bit ``k - first`` set for each edge k in [first, stop) whose far end holds more than ``d`` plus its weight.

    ``kappa`` None: the weights are ``edges.weights`` (a homogeneous medium),
    else the trapezoid rule of the kernels, ``h · |o| · (κ(p) + κ(q)) / 2``.
    Every far end must lie in the padded grid (so not for a voxel whose long
    edges may cross empty ones: the kernels test those edge by edge).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.crossing import Edges
    >>> from sss_core.solver.edge_masks import improving_edges
    >>> dist = np.array([0.5, 0.0, 3.0])  # voxel 1 settled at 0; its edges lead to 0 and 2, each of weight 1
    >>> edges = Edges(np.array([-1, 1]), np.ones(2), np.ones(2), np.zeros(3, np.int64), np.zeros(0, np.uint8))
    >>> bin(improving_edges(np.int64(1), 0.0, 0.0, 0, 2, dist, None, edges))  # only the far end at 3.0 improves
    '0b10'
    """
    steps, lengths, weights, _, _ = edges
    mask = np.uint64(0)
    pu = np.uint64(p)
    for k in range(first, stop):
        ku = np.uint64(k)
        q = pu + np.uint64(steps[ku])  # wraps round for a negative step, to the same voxel
        if kappa is None:
            nd = d + weights[ku]
        else:
            nd = d + lengths[ku] * (kp + kappa[q]) * 0.5
        mask |= np.uint64(nd < dist[q]) << np.uint64(k - first)
    return mask


@numba.njit(cache=True, nogil=True, inline="always")
def full_chunk(first: int | np.int64, stop: int | np.int64) -> np.uint64:
    """Every bit of the chunk [first, stop) set: each of its edges to be tested on its own.

    Examples
    --------
    >>> from sss_core.solver.edge_masks import full_chunk
    >>> bin(full_chunk(0, 3)), full_chunk(64, 128) == 2**64 - 1
    ('0b111', True)
    """
    n = np.uint64(stop - first)
    if n >= np.uint64(CHUNK):
        return ~np.uint64(0)
    return (np.uint64(1) << n) - np.uint64(1)
