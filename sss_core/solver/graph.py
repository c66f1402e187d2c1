"""The voxel graph: neighbourhood stencils, edge costs, and the scipy form of the graph.

Occupied voxels are nodes. Voxels u and v at integer offset o are joined when
both are occupied, o is in the stencil, and every voxel the straight segment
from u's centre to v's crosses is occupied too (:func:`segment_voxels`). The
stencils are

- 6 (faces), 18 (faces and edges) and 26 (faces, edges and corners): each
  component of o in {-1, 0, 1}; their segments cross no other voxel;
- 98 and 290: every *primitive* offset (gcd of the components' magnitudes 1)
  with components up to 2 (the 5×5×5 cube) or 3 (the 7×7×7 cube). A
  non-primitive offset such as (2, 0, 0) repeats a shorter one, so it would
  add nothing but edges.

The cost of the edge, per channel, is::

    c(u, v) = h · |o| · (κ(u) + κ(v)) / 2,

the DESIGN formula for every stencil: κ along a long edge is taken as the mean
of its two ends, not integrated over the voxels it crosses. That keeps the
cost symmetric and local (one κ read per end) and equal to the sum over the
crossed voxels wherever κ varies linearly, as it does across a smooth vein;
at a sharp κ step inside a long edge it is the trapezoidal rule's error of one
voxel or two.

Why the crossed voxels must be occupied: a long edge must not jump over empty
voxels or leave the object. An empty plane one voxel thick between two parts
stops every segment (each crosses the plane's interior), so light cannot
tunnel through a thin gap that the 26-neighbour graph respects. Two voxels
that touch only at a corner or an edge stay joined, as they are with 26.

How much the stencils overestimate a straight optical length (metrication) is
the largest ratio of the stencil's norm to the Euclidean one, the reciprocal
of the inradius of the convex hull of the unit directions ``o/|o|``. Its worst
facet's normal gives it in closed form (see tests/core/test_metrication.py):

==== ======== ====================================== =================
K    overest. worst facet normal                     along
==== ======== ====================================== =================
6    73.2 %   (1, 1, 1)                              (1, 1, 1)
18   22.5 %   (1, 1, 1) · √6/2 / √3                  (1, 1, 1)
26   12.8 %   (1, √2−1, √3−√2)                       (1, 0.41, 0.32)
98   4.94 %   (1, √5−2, √6−√5)                       (1, 0.24, 0.21)
290  2.48 %   (1, √10−3, √11−√10)                    (1, 0.16, 0.15)
==== ======== ====================================== =================

:func:`scipy_graph` builds the same graph as a ``scipy.sparse`` matrix with a
virtual super-source (the last node) joined to every seed; it is the oracle in
tests and the baseline in benchmarks, never part of the interactive path.
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    import scipy.sparse

#: The stencils, by their number of offsets.
NEIGHBOURHOODS = (6, 18, 26, 98, 290)
#: The largest component of an offset in the primitive stencils.
_PRIMITIVE_REACH = {98: 2, 290: 3}

#: The metrication bound of each stencil, as a fraction (0.128 is 12.8 %): the most a graph path between two
#: voxels exceeds the straight line, in the worst direction, from the closed forms of the table above (the norm of
#: the worst facet's normal, minus 1). With 18 an odd offset may add up to 1 − √2/2 of a voxel beyond it.
#: A measured value on a shape (:func:`sss_core.analysis.metrication.metrication_error`) is a mean and a largest excess
#: over the directions that shape holds: below the bound on long paths, more scattered near the seeds.
METRICATION_BOUNDS: dict[int, float] = {
    6: math.sqrt(3.0) - 1.0,
    18: math.sqrt(6.0) / 2.0 - 1.0,
    26: math.hypot(1.0, math.sqrt(2.0) - 1.0, math.sqrt(3.0) - math.sqrt(2.0)) - 1.0,
    98: math.hypot(1.0, math.sqrt(5.0) - 2.0, math.sqrt(6.0) - math.sqrt(5.0)) - 1.0,
    290: math.hypot(1.0, math.sqrt(10.0) - 3.0, math.sqrt(11.0) - math.sqrt(10.0)) - 1.0,
}


#: Voxel lengths a path may add beyond the bound: with 18 an offset whose coordinates sum to an odd number needs
#: one axis step more (diagonal steps keep the sum's parity), so a short path can exceed the bound's ratio.
METRICATION_PARITY_EXCESS: dict[int, float] = {18: 1.0 - math.sqrt(2.0) / 2.0}


def metrication_bound_note(neighbourhood: int) -> str:
    """What the bound leaves out, as a clause to follow it (empty for every stencil but 18).

    Examples
    --------
    >>> from sss_core.solver.graph import metrication_bound_note
    >>> metrication_bound_note(26)
    ''
    >>> print(metrication_bound_note(18))
    , plus up to 0.29 of a voxel where the offset's coordinates sum to an odd number
    """
    excess = METRICATION_PARITY_EXCESS.get(check_neighbourhood(neighbourhood))
    return "" if excess is None else (f", plus up to {excess:.2f} of a voxel where the offset's coordinates sum to an "
                                      "odd number")


def metrication_bound_text(neighbourhood: int) -> str:
    """The stencil's metrication bound as people read it, ``'12.8 %'``: the one wording every text uses.

    Examples
    --------
    >>> from sss_core.solver.graph import metrication_bound_text
    >>> [metrication_bound_text(n) for n in (6, 18, 26, 98, 290)]
    ['73.2 %', '22.5 %', '12.8 %', '4.9 %', '2.5 %']
    """
    return f"{100.0 * METRICATION_BOUNDS[check_neighbourhood(neighbourhood)]:.1f} %"


def metrication_bounds_sentence(neighbourhoods: tuple[int, ...] = NEIGHBOURHOODS) -> str:
    """The bounds of ``neighbourhoods`` in one clause, said to be worst cases over directions.

    Examples
    --------
    >>> from sss_core.solver.graph import metrication_bounds_sentence
    >>> metrication_bounds_sentence((6, 26, 290))
    'a straight path is at most 73.2 % too long with 6 neighbours, 12.8 % with 26 and 2.5 % with 290, in its worst direction (the bound)'
    """
    parts = [f"{metrication_bound_text(n)} with {n}" for n in neighbourhoods]
    parts[0] = parts[0].replace(" with ", " too long with ") + " neighbours"
    listed = ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]
    return f"a straight path is at most {listed}, in its worst direction (the bound)"


def check_neighbourhood(neighbourhood: object) -> int:
    """``neighbourhood`` as an int if it names a stencil; otherwise one sentence saying which do.

    Examples
    --------
    >>> from sss_core.solver.graph import check_neighbourhood
    >>> check_neighbourhood(98)
    98
    """
    if isinstance(neighbourhood, bool) or not isinstance(neighbourhood, (int, np.integer)) \
            or int(neighbourhood) not in NEIGHBOURHOODS:
        names = ", ".join(str(n) for n in NEIGHBOURHOODS[:-1]) + f" or {NEIGHBOURHOODS[-1]}"
        raise SSSInputError(f"The neighbourhood must be {names}; got {neighbourhood!r}.")
    return int(neighbourhood)


@functools.cache
def _stencil(neighbourhood: int) -> NDArray[np.int64]:
    reach = _PRIMITIVE_REACH.get(neighbourhood, 1)
    side = 2 * reach + 1
    offsets = np.array(list(np.ndindex(side, side, side)), dtype=np.int64) - reach
    size = np.abs(offsets)
    if reach == 1:
        order = size.sum(axis=1)
        keep = (order > 0) & (order <= {6: 1, 18: 2, 26: 3}[neighbourhood])
    else:
        keep = np.gcd.reduce(size, axis=1) == 1
    out = offsets[keep]
    out.setflags(write=False)
    return out


def stencil(neighbourhood: int) -> NDArray[np.int64]:
    """Integer offsets ``(K, 3)`` of a 6, 18, 26, 98 or 290 neighbourhood (read-only).

    Examples
    --------
    >>> from sss_core.solver.graph import stencil
    >>> [len(stencil(n)) for n in (6, 18, 26, 98, 290)]
    [6, 18, 26, 98, 290]
    >>> [2, 0, 0] in stencil(98).tolist(), [2, 1, 0] in stencil(98).tolist()
    (False, True)
    """
    return _stencil(check_neighbourhood(neighbourhood))


def segment_voxels(offset: tuple[int, int, int] | NDArray[np.int64]) -> NDArray[np.int64]:
    """Offsets ``(m, 3)`` of the voxels whose interior the segment from 0 to ``offset`` crosses, ends excluded.

    The segment joins voxel centres; it enters a new voxel where a coordinate
    crosses a half-integer. Between two consecutive crossings it lies inside
    one voxel, found at the interval's midpoint (exact rational arithmetic, so
    a segment through a voxel edge or corner, as (1, 1, 0) runs, crosses no
    voxel there).

    Examples
    --------
    >>> from sss_core.solver.graph import segment_voxels
    >>> segment_voxels((1, 1, 1)).tolist()
    []
    >>> segment_voxels((2, 1, 0)).tolist()
    [[1, 0, 0], [1, 1, 0]]
    >>> segment_voxels((2, 2, 1)).tolist()
    [[1, 1, 0], [1, 1, 1]]
    """
    components = [int(c) for c in offset]
    crossings = {Fraction(0), Fraction(1)}
    for c in components:
        crossings.update(Fraction(2 * m + 1, 2 * abs(c)) for m in range(abs(c)))
    times = sorted(crossings)
    cells: list[tuple[int, ...]] = []
    for start, stop in zip(times[:-1], times[1:], strict=True):
        middle = (start + stop) / 2
        cell = tuple(math.floor(middle * c + Fraction(1, 2)) for c in components)
        if cell != (0, 0, 0) and cell != tuple(components) and cell not in cells:
            cells.append(cell)
    return np.array(cells, dtype=np.int64).reshape(-1, 3)


@functools.cache
def _clearance(neighbourhood: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    parts = [segment_voxels(offset) for offset in stencil(neighbourhood)]
    start = np.zeros(len(parts) + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(part) for part in parts])
    crossed = np.concatenate(parts).astype(np.int64).reshape(-1, 3)
    start.setflags(write=False)
    crossed.setflags(write=False)
    return start, crossed


def edge_clearance(neighbourhood: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The voxels each stencil edge crosses, in CSR form: ``(start (K + 1,), offsets (M, 3))``.

    The edge along ``stencil(n)[k]`` crosses ``offsets[start[k]:start[k + 1]]``
    (relative to its first end); it exists only where they are all occupied.
    Every step from one end through the crossed voxels to the other changes
    each coordinate by at most one, so with the grid's empty padding an edge
    whose crossed voxels are occupied never leaves the grid.

    Examples
    --------
    >>> from sss_core.solver.graph import edge_clearance
    >>> start, crossed = edge_clearance(26)
    >>> int(start[-1])  # no 26-neighbour edge crosses a voxel
    0
    >>> start, crossed = edge_clearance(98)
    >>> len(start) - 1, int(start[-1])
    (98, 144)
    """
    return _clearance(check_neighbourhood(neighbourhood))


def linear_offsets(shape: tuple[int, int, int], offsets: NDArray[np.int64]) -> NDArray[np.int64]:
    """C-order linear index steps of the stencil offsets in a grid of this shape.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.graph import linear_offsets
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
    >>> from sss_core.solver.graph import scipy_graph
    >>> occupancy = np.zeros((5, 3, 3), dtype=bool)
    >>> occupancy[1:4, 1, 1] = True  # three voxels in a row
    >>> kappa = np.full((5, 3, 3, 1), 2.0)
    >>> seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    >>> matrix, nodes = scipy_graph(occupancy, kappa, 0.5, np.array([seed]), np.zeros(1))
    >>> (dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0).tolist()  # h·κ per step
    [0.0, 1.0, 2.0]
    """
    import scipy.sparse  # the oracle's only need of scipy; the CLI reads the stencil names without it

    occupied = np.flatnonzero(occupancy)
    node_of = np.full(occupancy.size, -1, dtype=np.int64)
    node_of[occupied] = np.arange(len(occupied))
    k = kappa.reshape(-1, kappa.shape[-1])[:, channel] if kappa.ndim == 4 else kappa.reshape(-1)
    coords = np.stack(np.unravel_index(occupied, occupancy.shape), axis=1)
    shape = np.asarray(occupancy.shape)
    rows, cols, weights = [], [], []
    start, crossed = edge_clearance(neighbourhood)

    def occupied_at(offset: NDArray[np.int64]) -> NDArray[np.int64]:
        """The node at every occupied voxel's ``offset``; -1 where that is empty or outside the grid."""
        other = coords + offset
        inside = np.all((other >= 0) & (other < shape), axis=1)
        target = np.full(len(occupied), -1, dtype=np.int64)
        target[inside] = node_of[np.ravel_multi_index(other[inside].T, occupancy.shape)]
        return target

    for index, offset in enumerate(stencil(neighbourhood)):
        target = occupied_at(offset)
        ok = target >= 0
        for step in crossed[start[index]:start[index + 1]]:
            ok &= occupied_at(step) >= 0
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
