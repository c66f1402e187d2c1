"""The numba kernels of the ``spreading`` radiance model (:mod:`sss_core.spreading` holds the model and its derivation).

``path_roots`` finds the seed at the root of every voxel's path in the
solver's tree; ``spreading_kernel`` evaluates the model's equation (1) at
given voxels; ``surface_shell`` lists the voxels a surface vertex reads.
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


@numba.njit(cache=True, nogil=True, parallel=True)
def path_roots(depth: NDArray[np.float64], predecessor: NDArray[np.int32], occupied: NDArray[np.int64]
                ) -> NDArray[np.int32]:
    """``(C, n)`` the root (seed voxel) of every reached occupied voxel's path, -1 elsewhere; one channel a thread.

    Each voxel's root is found once, walking up its path until a voxel whose
    root is known.
    """
    n_channels, size = depth.shape
    roots = np.full((n_channels, size), -1, dtype=np.int32)
    for c in numba.prange(n_channels):
        root = roots[c]
        stack = np.empty(size, dtype=np.int64)
        for v in occupied:
            if root[v] >= 0 or not np.isfinite(depth[c, v]):
                continue
            top = 0
            u = v
            while root[u] < 0 and predecessor[c, u] >= 0:
                stack[top] = u
                top += 1
                u = predecessor[c, u]
            r = root[u] if root[u] >= 0 else u
            root[u] = r
            for i in range(top):
                root[stack[i]] = r
    return roots


@numba.njit(cache=True, nogil=True, parallel=True)
def spreading_kernel(
    depth: NDArray[np.float64],
    roots: NDArray[np.int32],
    occupied: NDArray[np.int64],
    seed_number: NDArray[np.int32],
    seed_depth: NDArray[np.float64],
    level_loss: NDArray[np.float64],
    face_loss: NDArray[np.float64],
    slab_const: NDArray[np.float64],
    sb: NDArray[np.float64],
    to_transport: NDArray[np.float64],
    patch: NDArray[np.float64],
    surface_const: NDArray[np.float64],
    s0: NDArray[np.float64],
    travel: NDArray[np.float64],
    shape: tuple[int, int, int],
    out: NDArray[np.float64],
) -> None:
    """Fill ``out`` (C, n) with −ln(L/I) of (1) at the reached occupied voxels, the voxels split among the threads.

    Per seed and channel: ``level_loss`` −ln(F_t R_d/π), ``face_loss`` its own
    lit face, d_s + level_loss − ln S(0, p), ``slab_const``
    −ln(e^(2(s0+sb)) − 1) + 2sb, −inf without absorption (nothing is lost on
    the way, and there is no patch to spread over), ``surface_const`` −ln of the
    beside-the-surface law's constant (its sources apart); ``travel`` ``(k, 3)``
    the light's direction of travel at each seed.
    """
    n_channels = depth.shape[0]
    plane = shape[1] * shape[2]
    for index in numba.prange(occupied.shape[0]):
        w = occupied[index]
        own = seed_number[w]
        for c in range(n_channels):
            r = roots[c, w]
            if r < 0:
                continue
            s = seed_number[r]
            if s < 0:  # a tree whose root is not a seed cannot happen for a solve of these seeds
                continue
            if w == r:
                out[c, w] = face_loss[c, s]
                continue
            if slab_const[c, s] == -np.inf:
                out[c, w] = seed_depth[s] + level_loss[c, s]
                continue
            t = max(depth[c, w] - seed_depth[s], 1e-12) * to_transport[c, s]
            decay = np.exp(-t)
            x = t + 2.0 * sb[c, s]
            # G·S, the slab under a lit disc, in linear terms (e^(−t) shared with F).
            slab = np.exp(-slab_const[c, s]) * decay / (1.0 - np.exp(-2.0 * x)) if x < 20.0 else \
                np.exp(-slab_const[c, s]) * decay
            p = patch[c, s]
            q = p * p / (np.sqrt(t * t + p * p) + t)
            mixed = min(slab, 1.0) * (-np.expm1(-q) if q < 40.0 else 1.0)
            # How much the path goes into the object along the light (a slab) or beside the lit surface.
            dx = w // plane - r // plane
            dy = (w // shape[2]) % shape[1] - (r // shape[2]) % shape[1]
            dz = w % shape[2] - r % shape[2]
            norm = np.sqrt(dx * dx + dy * dy + dz * dz)
            along = (dx * travel[s, 0] + dy * travel[s, 1] + dz * travel[s, 2]) / norm if norm > 0 else 1.0
            along = min(max(along, 0.0), 1.0)
            if along < 1.0:
                real, virtual = s0[c, s], s0[c, s] + 2.0 * sb[c, s]
                sources = real * np.exp(-real * real / (2.0 * t)) + virtual * np.exp(-virtual * virtual / (2.0 * t))
                beside = min(np.exp(-surface_const[c, s]) * sources * decay / (t * np.sqrt(t))
                             / (1.0 + 1.0 / (t + 1.0 / 3.0)), 1.0)
                mixed = along * mixed + (1.0 - along) * beside
            loss = seed_depth[s] + level_loss[c, s] - np.log(mixed) if mixed > 0.0 else np.inf
            if own >= 0:  # a lit voxel shows at least its own lit face
                loss = min(loss, face_loss[c, own])
            out[c, w] = loss
