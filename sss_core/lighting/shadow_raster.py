"""Numba kernels of the reflective shadow map: a depth-buffer raster of the triangles and the map's channels.

See :func:`sss_core.lighting.light.render_shadow_map`, which frames the map and calls
these; the edge functions and tie rule are the ``scan`` voxelizer's, so a
pixel centre on a shared edge belongs to exactly one triangle.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.geometry.voxelize import canonical_edge


@numba.njit(cache=True, nogil=True)
def _rasterize_nearest(
    screen: NDArray[np.float64], key: NDArray[np.float64], faces: NDArray[np.int64], drawn: NDArray[np.bool_],
    nearest: NDArray[np.float64], face_of: NDArray[np.int64],
) -> None:
    """Depth-buffer the ``drawn`` triangles: per pixel, the smallest interpolated ``key`` and its face (-1: none).

    ``screen`` holds each vertex's (column, row) with pixel centres at whole
    numbers; ``key`` is affine in screen space over a triangle (distance for an
    orthographic map, −1/depth for a perspective one), so its barycentric
    interpolation is exact. ``nearest`` must start at +inf and ``face_of`` at -1.

    A pixel centre is in a triangle when its three edge functions have one
    sign, with the canonical evaluation and tie rule of the ``scan``
    voxelizer, so the two triangles of an edge agree bit for bit. Each edge's
    set-up and each row's first product are hoisted out of the pixel loop (the
    same float operations on the same values), and the sign tests are
    branch-free: a pixel costs one unpredictable branch.
    """
    rows, cols = nearest.shape
    for f in range(faces.shape[0]):
        if not drawn[f]:
            continue
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, ay, bx, by, cx, cy = screen[a, 0], screen[a, 1], screen[b, 0], screen[b, 1], screen[c, 0], screen[c, 1]
        x_lo, x_hi = max(int(np.ceil(min(ax, bx, cx))), 0), min(int(np.floor(max(ax, bx, cx))), cols - 1)
        y_lo, y_hi = max(int(np.ceil(min(ay, by, cy))), 0), min(int(np.floor(max(ay, by, cy))), rows - 1)
        if x_lo > x_hi or y_lo > y_hi:
            continue
        # Edge e is opposite corner e: (b, c), (c, a), (a, b); its function is corner e's barycentric weight.
        x0, y0, dx0, dy0, f0, t0 = canonical_edge(screen, b, c)
        x1, y1, dx1, dy1, f1, t1 = canonical_edge(screen, c, a)
        x2, y2, dx2, dy2, f2, t2 = canonical_edge(screen, a, b)
        if t0 == 0.0 or t1 == 0.0 or t2 == 0.0:
            continue  # an edge seen end-on: the triangle has no area on the map
        ka, kb, kc = key[a], key[b], key[c]
        for row in range(y_lo, y_hi + 1):
            y = float(row)
            r0, r1, r2 = dx0 * (y - y0), dx1 * (y - y1), dx2 * (y - y2)
            for col in range(x_lo, x_hi + 1):
                x = float(col)
                w0 = (r0 - dy0 * (x - x0)) * f0
                w1 = (r1 - dy1 * (x - x1)) * f1
                w2 = (r2 - dy2 * (x - x2)) * f2
                g0 = w0 if w0 != 0.0 else t0
                g1 = w1 if w1 != 0.0 else t1
                g2 = w2 if w2 != 0.0 else t2
                if ((g0 > 0.0) & (g1 > 0.0) & (g2 > 0.0)) | ((g0 < 0.0) & (g1 < 0.0) & (g2 < 0.0)):
                    total = w0 + w1 + w2
                    if total != 0.0:
                        value = (w0 * ka + w1 * kb + w2 * kc) / total
                        if value < nearest[row, col]:
                            nearest[row, col] = value
                            face_of[row, col] = f


@numba.njit(cache=True, nogil=True)
def _shade_shadow_map(
    face_of: NDArray[np.int64], nearest: NDArray[np.float64], normals: NDArray[np.float64],
    perspective: bool, eye: NDArray[np.float64], u: NDArray[np.float64], v: NDArray[np.float64],
    w: NDArray[np.float64], scale: float, data: NDArray[np.float32], distance: NDArray[np.float32],
) -> None:
    """Positions, N·L and distances of the first hits, one pixel at a time.

    Orthographic (``perspective`` False): the ray of pixel (px, py) starts at
    ``eye + scale (px u + py v)`` and runs along ``w``; ``nearest`` is its
    distance. Perspective: it starts at ``eye`` and runs along the unit vector
    of ``w + scale (px u + py v)``; ``nearest`` is −1/depth along ``w``.
    px, py are in [−1, 1], py up, row 0 at the top.
    """
    rows, cols = face_of.shape
    for row in range(rows):
        py = (rows - 1 - row + 0.5) / rows * 2.0 - 1.0
        for col in range(cols):
            f = face_of[row, col]
            if f < 0:
                for ch in range(3):
                    data[row, col, ch] = np.nan
                data[row, col, 3] = 0.0
                distance[row, col] = np.inf
                continue
            px = (col + 0.5) / cols * 2.0 - 1.0
            if perspective:
                dx = w[0] + scale * (px * u[0] + py * v[0])
                dy = w[1] + scale * (px * u[1] + py * v[1])
                dz = w[2] + scale * (px * u[2] + py * v[2])
                length = np.sqrt(dx * dx + dy * dy + dz * dz)
                t = (-1.0 / nearest[row, col]) * length
                dx, dy, dz = dx / length, dy / length, dz / length
                ox, oy, oz = eye[0], eye[1], eye[2]
            else:
                dx, dy, dz = w[0], w[1], w[2]
                t = nearest[row, col]
                ox = eye[0] + scale * (px * u[0] + py * v[0])
                oy = eye[1] + scale * (px * u[1] + py * v[1])
                oz = eye[2] + scale * (px * u[2] + py * v[2])
            data[row, col, 0] = ox + dx * t
            data[row, col, 1] = oy + dy * t
            data[row, col, 2] = oz + dz * t
            # N·L with L from the hit towards the light: −ray direction.
            n_dot_l = -(normals[f, 0] * dx + normals[f, 1] * dy + normals[f, 2] * dz)
            data[row, col, 3] = max(n_dot_l, 0.0)
            distance[row, col] = t
