"""The edge functions of the triangle scan conversions, on scalars, shared by the numba and CUDA kernels.

The ``scan`` voxelizer (:mod:`sss_core.geometry.voxelize`), the shadow-map raster
(:mod:`sss_core.lighting.shadow_raster`) and the gpu backend's kernels
(:mod:`sss_core.backends.gpu.kernels`, which numba-cuda compiles these same functions
into) all place a column or pixel centre against a triangle's edges with
these, so the two triangles of a shared edge agree bit for bit in each of
them. They take coordinates, not arrays, so a CUDA kernel and numba-cuda's
simulator can call them as they are.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def canonical_edge_of(px: float, py: float, qx: float, qy: float) -> tuple[float, float, float, float, float, float]:
    """Start, step, orientation and tie sign of the edge from (px, py) to (qx, qy), from its smaller (x, y) end.

    Returns ``(x0, y0, dx, dy, flip, tie)``: the edge function at (x, y) is
    ``flip · (dx (y − y0) − dy (x − x0))``, and ``tie`` is its sign for a
    point exactly on the edge (simulation of simplicity), already multiplied by
    ``flip``; 0 for an edge seen end-on.

    Examples
    --------
    >>> from sss_core.geometry.edge_functions import canonical_edge_of
    >>> canonical_edge_of(1.0, 0.0, 0.0, 0.0)
    (0.0, 0.0, 1.0, 0.0, -1.0, -1.0)
    """
    flip = 1.0
    if qx < px or (qx == px and qy < py):
        px, py, qx, qy = qx, qy, px, py
        flip = -1.0
    dx, dy = qx - px, qy - py
    if dy != 0.0:
        tie = -1.0 if dy > 0.0 else 1.0
    elif dx != 0.0:
        tie = 1.0 if dx > 0.0 else -1.0
    else:
        tie = 0.0
    return px, py, dx, dy, flip, tie * flip


@numba.njit(cache=True, nogil=True, inline="always")
def edge_side_of(px: float, py: float, qx: float, qy: float, x: float, y: float) -> tuple[float, int]:
    """Edge function of the directed edge (px, py) → (qx, qy) at (x, y), and its sign with ties broken.

    The value is twice the signed area of (p, q, point); a zero value takes
    the sign the point would have after a move by (ε, ε²); 0 only for an edge
    that projects to a point.

    Examples
    --------
    >>> from sss_core.geometry.edge_functions import edge_side_of
    >>> edge_side_of(0.0, 0.0, 1.0, 0.0, 0.5, 1.0), edge_side_of(1.0, 0.0, 0.0, 0.0, 0.5, 1.0)
    ((1.0, 1), (-1.0, -1))
    """
    x0, y0, dx, dy, flip, tie = canonical_edge_of(px, py, qx, qy)
    value = flip * (dx * (y - y0) - dy * (x - x0))
    if value > 0.0:
        return value, 1
    if value < 0.0:
        return value, -1
    return value, int(tie)
