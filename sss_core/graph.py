"""The voxel graph: neighbourhood stencils, edge costs, and the scipy form of the graph.

Occupied voxels are nodes. Voxels u and v at integer offset o (each component
in {-1, 0, 1}) are joined when both are occupied and o is in the stencil:
6 (faces), 18 (faces and edges) or 26 (faces, edges and corners). The cost of
the edge, per channel, is

    c(u, v) = h · |o| · (κ(u) + κ(v)) / 2.

:func:`scipy_graph` builds the same graph as a ``scipy.sparse`` matrix with a
virtual super-source (the last node) joined to every seed; it is the oracle in
tests and the baseline in benchmarks, never part of the interactive path.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

NEIGHBOURHOODS = (6, 18, 26)


def stencil(neighbourhood: int) -> NDArray[np.int64]:
    """Integer offsets ``(K, 3)`` of a 6, 18 or 26 neighbourhood.

    Examples
    --------
    >>> from sss_core.graph import stencil
    >>> [len(stencil(n)) for n in (6, 18, 26)]
    [6, 18, 26]
    """
    if neighbourhood not in NEIGHBOURHOODS:
        raise SSSInputError(f"The neighbourhood must be 6, 18 or 26; got {neighbourhood}.")
    offsets = np.array([o for o in np.ndindex(3, 3, 3)], dtype=np.int64) - 1
    order = np.abs(offsets).sum(axis=1)
    keep = (order > 0) & (order <= {6: 1, 18: 2, 26: 3}[neighbourhood])
    return offsets[keep]


def linear_offsets(shape: tuple[int, int, int], offsets: NDArray[np.int64]) -> NDArray[np.int64]:
    """C-order linear index steps of the stencil offsets in a grid of this shape.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.graph import linear_offsets
    >>> linear_offsets((4, 5, 6), np.array([[1, 0, 0], [0, 1, 0], [0, 0, -1]])).tolist()
    [30, 6, -1]
    """
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    return offsets @ strides


def scipy_graph(
    occupancy: NDArray[np.bool_],
    kappa: NDArray[np.float64],
    voxel_size: float,
    seed_index: NDArray[np.int64],
    seed_depth: NDArray[np.float64],
    *,
    neighbourhood: int = 26,
    channel: int = 0,
    source_offset: float = 1.0,
) -> tuple[scipy.sparse.csr_matrix, NDArray[np.int64]]:
    """One channel's graph as a CSR matrix with a super-source, for ``scipy.sparse.csgraph``.

    Returns the matrix (occupied voxels in C order, then the super-source) and
    the linear grid index of each node. The super-source edges weigh
    ``seed_depth + source_offset``, since an explicit zero would be dropped by
    scipy; subtract ``source_offset`` from the distances.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.sparse.csgraph import dijkstra
    >>> from sss_core.graph import scipy_graph
    >>> occupancy = np.zeros((5, 3, 3), dtype=bool)
    >>> occupancy[1:4, 1, 1] = True  # three voxels in a row
    >>> kappa = np.full((5, 3, 3, 1), 2.0)
    >>> seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    >>> matrix, nodes = scipy_graph(occupancy, kappa, 0.5, np.array([seed]), np.zeros(1))
    >>> (dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0).tolist()  # h·κ per step
    [0.0, 1.0, 2.0]
    """
    occupied = np.flatnonzero(occupancy)
    node_of = np.full(occupancy.size, -1, dtype=np.int64)
    node_of[occupied] = np.arange(len(occupied))
    k = kappa.reshape(-1, kappa.shape[-1])[:, channel] if kappa.ndim == 4 else kappa.reshape(-1)
    coords = np.stack(np.unravel_index(occupied, occupancy.shape), axis=1)
    shape = np.asarray(occupancy.shape)
    rows, cols, weights = [], [], []
    for offset in stencil(neighbourhood):
        other = coords + offset
        inside = np.all((other >= 0) & (other < shape), axis=1)
        target = np.full(len(occupied), -1, dtype=np.int64)
        target[inside] = node_of[np.ravel_multi_index(other[inside].T, occupancy.shape)]
        ok = target >= 0
        rows.append(np.flatnonzero(ok))
        cols.append(target[ok])
        weights.append(voxel_size * np.linalg.norm(offset) * (k[occupied[ok]] + k[occupied[target[ok]]]) / 2.0)
    source = len(occupied)
    seed_nodes = node_of[seed_index]
    if np.any(seed_nodes < 0):
        raise SSSInputError("A seed lies in an empty voxel; seeds must be occupied voxels.")
    rows.append(np.full(len(seed_nodes), source))
    cols.append(seed_nodes)
    weights.append(np.asarray(seed_depth, dtype=np.float64) + source_offset)
    matrix = scipy.sparse.csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(source + 1, source + 1)
    )
    return matrix, occupied
