"""The CUDA kernels of the ``gpu`` backend (numba-cuda), which numba-cuda's simulator also runs without a GPU.

Solver (:mod:`sss_core.backends.gpu.solver`): a label-correcting relaxation over
bricks of ``side``³ voxels, as in the Fast Iterative Method. A CUDA block
owns one active brick, a thread one voxel v of it, and every thread *pulls*:
for each stencil edge (u, v) whose crossed voxels are occupied
(:func:`sss_core.solver.graph.edge_clearance`) it tries
D_c(u) + h·|o|·(κ_c(u) + κ_c(v))/2 for every channel c and keeps the
smallest, with u as predecessor. The block repeats that until a sweep of its
brick changes nothing (a front crosses the brick in one launch), so only v's
thread ever writes v: D and its predecessor always agree, and a read of a
neighbour that another block is lowering sees the old or the new value, both
upper bounds. A brick that changed activates itself and the bricks within
the stencil's reach for the next round (its 26 neighbours on a GPU, whose
bricks of 8 are wider than the 290 stencil's reach of 3 voxels). When a round changes nothing, every voxel satisfies
D(v) = min over edges of D(u) + c(u, v) with its seeds' values as upper
bounds: the fixed point of the Bellman equations, which for non-negative
edge costs is exactly the shortest-path solution, with the same sums as
Dijkstra along the same paths (the edge cost is the CPU solvers'
``length · (κ(u) + κ(v)) · 0.5``).

Voxelization and the shadow map scan-convert the triangles, one thread per
triangle, with the edge functions the numba ``scan`` voxelizer and raster use
(:mod:`sss_core.geometry.edge_functions`, compiled by numba-cuda from the same
functions); crossings toggle voxels with atomic XORs, and the raster keeps
the nearest face per pixel with atomic minima (value first, then the lowest
face index among equal values, which is the numba raster's tie rule). Seeds
bin the lit pixels with atomic sums; shading reads D at the vertices' corner
voxels (:class:`sss_core.shading.radiance.VertexSampler`).
"""

from __future__ import annotations

import math

import numba
from numba import cuda

from sss_core.geometry.edge_functions import canonical_edge_of, edge_side_of

_CACHE = True
#: The relaxation runs blocks of 8³ = 512 threads, which a kernel of more than 128 registers a thread could not
#: launch with (65,536 a block): the launch bound makes the compiler fit them. (The simulator takes no such option.)
_RELAX_OPTIONS = {} if numba.config.ENABLE_CUDASIM else {"launch_bounds": 512}


# ---------------------------------------------------------------------------------------------------------- solver


@cuda.jit(device=True)
def _brick_of(x: int, y: int, z: int, side: int, bricks_y: int, bricks_z: int) -> int:
    return ((x // side) * bricks_y + y // side) * bricks_z + z // side


@cuda.jit(cache=_CACHE)
def place_seeds(seed_index, seed_depth, ny, nz, side, bricks_y, bricks_z, dist, changed):
    """D at each (unique) seed voxel from its super-source edge; its brick starts active."""
    s = cuda.grid(1)
    if s >= seed_index.shape[0]:
        return
    v = seed_index[s]
    for c in range(dist.shape[0]):
        dist[c, v] = seed_depth[s, c]
    changed[_brick_of(v // (ny * nz), (v // nz) % ny, v % nz, side, bricks_y, bricks_z)] = 1


@cuda.jit(cache=_CACHE)
def fill(values, value):
    """Every element of the 1-D ``values`` set to ``value`` (compiled once per element type)."""
    i = cuda.grid(1)
    if i < values.shape[0]:
        values[i] = value


@cuda.jit(cache=_CACHE)
def mark_occupied_bricks(occupancy, ny, nz, side, bricks_y, bricks_z, has_voxels):
    """has_voxels[b] = 1 for each brick holding an occupied voxel (zeros on entry)."""
    v = cuda.grid(1)
    if v < occupancy.shape[0] and occupancy[v] != 0:
        has_voxels[_brick_of(v // (ny * nz), (v // nz) % ny, v % nz, side, bricks_y, bricks_z)] = 1


@cuda.jit(cache=_CACHE, **_RELAX_OPTIONS)
def relax_active_bricks(active, side, max_sweeps, occupancy, kappa, uniform_kappa, offsets, lengths,
                        crossed_start, crossed, nx, ny, nz, bricks_y, bricks_z, dist, pred, changed):
    """Pull relaxations of one active brick per block until a sweep changes nothing (see the module doc)."""
    brick = active[cuda.blockIdx.x]
    local = cuda.threadIdx.x
    flag = cuda.shared.array(1, numba.int32)
    bz = brick % bricks_z
    by = (brick // bricks_z) % bricks_y
    bx = brick // (bricks_z * bricks_y)
    x = bx * side + local // (side * side)
    y = by * side + (local // side) % side
    z = bz * side + local % side
    v = (x * ny + y) * nz + z
    mine = x < nx and y < ny and z < nz
    if mine:
        mine = occupancy[v] != 0
    n_channels = dist.shape[0]
    any_change = False
    for _ in range(max_sweeps):
        if local == 0:
            flag[0] = 0
        cuda.syncthreads()
        if mine:
            improved = False
            for k in range(offsets.shape[0]):
                ux = x + offsets[k, 0]
                uy = y + offsets[k, 1]
                uz = z + offsets[k, 2]
                if ux < 0 or uy < 0 or uz < 0 or ux >= nx or uy >= ny or uz >= nz:
                    continue
                u = (ux * ny + uy) * nz + uz
                if occupancy[u] == 0:
                    continue
                clear = True
                # The crossed voxels lie in the box spanned by v and u, so inside the grid.
                for m in range(crossed_start[k], crossed_start[k + 1]):
                    if occupancy[((x + crossed[m, 0]) * ny + y + crossed[m, 1]) * nz + z + crossed[m, 2]] == 0:
                        clear = False
                        break
                if not clear:
                    continue
                for c in range(n_channels):
                    k_u = kappa[c, 0]
                    k_v = kappa[c, 0]
                    if uniform_kappa == 0:
                        k_u = kappa[c, u]
                        k_v = kappa[c, v]
                    candidate = dist[c, u] + lengths[k] * (k_u + k_v) * 0.5
                    if candidate < dist[c, v]:
                        dist[c, v] = candidate
                        pred[c, v] = u
                        improved = True
            if improved:
                flag[0] = 1
        cuda.syncthreads()
        again = flag[0]
        cuda.syncthreads()  # every thread has read the flag before thread 0 clears it
        if again == 0:
            break
        any_change = True
    if local == 0 and any_change:
        changed[brick] = 1


@cuda.jit(cache=_CACHE)
def mark_next_bricks(changed, has_voxels, reach, bricks_x, bricks_y, bricks_z, active, count):
    """Append to ``active`` every occupied brick within ``reach`` bricks of one that changed; ``count`` counts them."""
    b = cuda.grid(1)
    if b >= has_voxels.shape[0] or has_voxels[b] == 0:
        return
    bz = b % bricks_z
    by = (b // bricks_z) % bricks_y
    bx = b // (bricks_z * bricks_y)
    hit = False
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            for dz in range(-reach, reach + 1):
                cx = bx + dx
                cy = by + dy
                cz = bz + dz
                if cx >= 0 and cy >= 0 and cz >= 0 and cx < bricks_x and cy < bricks_y and cz < bricks_z:
                    if changed[(cx * bricks_y + cy) * bricks_z + cz] != 0:
                        hit = True
    if hit:
        active[cuda.atomic.add(count, 0, 1)] = b


@cuda.jit(cache=_CACHE)
def clear_int(values):
    """Zero a 1-D int array."""
    i = cuda.grid(1)
    if i < values.shape[0]:
        values[i] = 0


# ---------------------------------------------------------------------------------------------------- voxelization


@cuda.jit(cache=_CACHE)
def scan_faces(uvw, faces, toggles):
    """One triangle per thread: toggle the first voxel centre at or above its crossing of every column it covers.

    ``uvw`` holds the vertices in voxel units (voxel (i, j, k)'s centre at
    (i, j, k)); the loop is :func:`sss_core.geometry.voxelize._scan_parity`'s, with
    ``toggles`` ``(nx, ny, nz)`` int32 XORed atomically.
    """
    f = cuda.grid(1)
    if f >= faces.shape[0]:
        return
    nx, ny, nz = toggles.shape
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    ax, ay, az = uvw[a, 0], uvw[a, 1], uvw[a, 2]
    bx, by, bz = uvw[b, 0], uvw[b, 1], uvw[b, 2]
    cx, cy, cz = uvw[c, 0], uvw[c, 1], uvw[c, 2]
    i_lo = max(int(math.ceil(min(ax, bx, cx))), 0)
    i_hi = min(int(math.floor(max(ax, bx, cx))), nx - 1)
    j_lo = max(int(math.ceil(min(ay, by, cy))), 0)
    j_hi = min(int(math.floor(max(ay, by, cy))), ny - 1)
    for i in range(i_lo, i_hi + 1):
        x = float(i)
        for j in range(j_lo, j_hi + 1):
            y = float(j)
            w_a, s_a = edge_side_of(bx, by, cx, cy, x, y)
            if s_a == 0:
                continue
            w_b, s_b = edge_side_of(cx, cy, ax, ay, x, y)
            if s_b != s_a:
                continue
            w_c, s_c = edge_side_of(ax, ay, bx, by, x, y)
            if s_c != s_a:
                continue
            total = w_a + w_b + w_c
            if total == 0.0:
                continue
            z = (w_a * az + w_b * bz + w_c * cz) / total
            k = max(int(math.ceil(z)), 0)
            if k < nz:
                cuda.atomic.xor(toggles, (i, j, k), 1)


@cuda.jit(cache=_CACHE)
def column_parity(toggles, inside):
    """The running XOR up each column (i, j): 1 where an odd number of crossings lie below the centre."""
    i, j = cuda.grid(2)
    nx, ny, nz = toggles.shape
    if i >= nx or j >= ny:
        return
    running = 0
    for k in range(nz):
        running ^= toggles[i, j, k]
        inside[i, j, k] = running if 0 < i < nx - 1 and 0 < j < ny - 1 and 0 < k < nz - 1 else 0


# ------------------------------------------------------------------------------------------------------ shadow map


@cuda.jit(cache=_CACHE)
def raster_faces(screen, key, faces, drawn, stage, nearest, face_of):
    """One triangle per thread over its pixels: stage 0 keeps the smallest ``key``, stage 1 the face that gives it.

    The pixel test and interpolation are :func:`sss_core.lighting.shadow_raster._rasterize_nearest`'s;
    both stages run this one kernel, so they compute the very same values.
    """
    f = cuda.grid(1)
    if f >= faces.shape[0] or drawn[f] == 0:
        return
    rows, cols = nearest.shape
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    ax, ay, bx, by, cx, cy = screen[a, 0], screen[a, 1], screen[b, 0], screen[b, 1], screen[c, 0], screen[c, 1]
    x_lo = max(int(math.ceil(min(ax, bx, cx))), 0)
    x_hi = min(int(math.floor(max(ax, bx, cx))), cols - 1)
    y_lo = max(int(math.ceil(min(ay, by, cy))), 0)
    y_hi = min(int(math.floor(max(ay, by, cy))), rows - 1)
    if x_lo > x_hi or y_lo > y_hi:
        return
    x0, y0, dx0, dy0, f0, t0 = canonical_edge_of(bx, by, cx, cy)
    x1, y1, dx1, dy1, f1, t1 = canonical_edge_of(cx, cy, ax, ay)
    x2, y2, dx2, dy2, f2, t2 = canonical_edge_of(ax, ay, bx, by)
    if t0 == 0.0 or t1 == 0.0 or t2 == 0.0:
        return
    ka, kb, kc = key[a], key[b], key[c]
    for row in range(y_lo, y_hi + 1):
        y = float(row)
        r0 = dx0 * (y - y0)
        r1 = dx1 * (y - y1)
        r2 = dx2 * (y - y2)
        for col in range(x_lo, x_hi + 1):
            x = float(col)
            w0 = (r0 - dy0 * (x - x0)) * f0
            w1 = (r1 - dy1 * (x - x1)) * f1
            w2 = (r2 - dy2 * (x - x2)) * f2
            g0 = w0 if w0 != 0.0 else t0
            g1 = w1 if w1 != 0.0 else t1
            g2 = w2 if w2 != 0.0 else t2
            if (g0 > 0.0 and g1 > 0.0 and g2 > 0.0) or (g0 < 0.0 and g1 < 0.0 and g2 < 0.0):
                total = w0 + w1 + w2
                if total != 0.0:
                    value = (w0 * ka + w1 * kb + w2 * kc) / total
                    if stage == 0:
                        cuda.atomic.min(nearest, (row, col), value)
                    elif value == nearest[row, col]:
                        cuda.atomic.min(face_of, (row, col), f)


@cuda.jit(cache=_CACHE)
def shade_shadow_map(face_of, nearest, normals, perspective, eye, u, v, w, scale, no_face, data, distance):
    """Positions, N·L and distances of the first hits, one pixel per thread (:func:`sss_core.lighting.shadow_raster._shade_shadow_map`)."""
    row, col = cuda.grid(2)
    rows, cols = face_of.shape
    if row >= rows or col >= cols:
        return
    f = face_of[row, col]
    if f == no_face:
        for ch in range(3):
            data[row, col, ch] = math.nan
        data[row, col, 3] = 0.0
        distance[row, col] = math.inf
        return
    py = (rows - 1 - row + 0.5) / rows * 2.0 - 1.0
    px = (col + 0.5) / cols * 2.0 - 1.0
    if perspective != 0:
        dx = w[0] + scale * (px * u[0] + py * v[0])
        dy = w[1] + scale * (px * u[1] + py * v[1])
        dz = w[2] + scale * (px * u[2] + py * v[2])
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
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
    n_dot_l = -(normals[f, 0] * dx + normals[f, 1] * dy + normals[f, 2] * dz)
    data[row, col, 3] = max(n_dot_l, 0.0)
    distance[row, col] = t


# ----------------------------------------------------------------------------------------------------------- seeds


@cuda.jit(cache=_CACHE)
def bin_seed_hits(data, point_light, eye, occupancy, origin, voxel_size, weight_sum, hit_count):
    """Add each lit pixel's N·L (÷ r² for a point light) to its voxel, or the nearest occupied one of its 3×3×3 block.

    The rule of :func:`sss_core.lighting.seeds._bin_hits` (ties to the first in (di, dj, dk) order), in a dense accumulator.
    """
    row, col = cuda.grid(2)
    if row >= data.shape[0] or col >= data.shape[1]:
        return
    n_dot_l = data[row, col, 3]
    if not n_dot_l > 0.0:
        return
    nx, ny, nz = occupancy.shape
    x = float(data[row, col, 0])
    y = float(data[row, col, 1])
    z = float(data[row, col, 2])
    weight = float(n_dot_l)
    if point_light != 0:
        weight = weight / ((x - eye[0]) ** 2 + (y - eye[1]) ** 2 + (z - eye[2]) ** 2)
    fx = (x - origin[0]) / voxel_size
    fy = (y - origin[1]) / voxel_size
    fz = (z - origin[2]) / voxel_size
    i = min(max(int(math.floor(fx + 0.5)), 1), nx - 2)
    j = min(max(int(math.floor(fy + 0.5)), 1), ny - 2)
    k = min(max(int(math.floor(fz + 0.5)), 1), nz - 2)
    if occupancy[i, j, k] == 0:
        best = math.inf
        bi, bj, bk = -1, -1, -1
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    if occupancy[i + di, j + dj, k + dk] != 0:
                        d2 = (i + di - fx) ** 2 + (j + dj - fy) ** 2 + (k + dk - fz) ** 2
                        if d2 < best:
                            best, bi, bj, bk = d2, i + di, j + dj, k + dk
        if bi < 0:
            return
        i, j, k = bi, bj, bk
    linear = (i * ny + j) * nz + k
    cuda.atomic.add(weight_sum, linear, weight)
    cuda.atomic.add(hit_count, linear, 1)


@cuda.jit(cache=_CACHE)
def gather_hit_voxels(hit_count, found, count):
    """Append every voxel holding a hit to ``found`` (in no order); ``count`` counts them."""
    v = cuda.grid(1)
    if v < hit_count.shape[0] and hit_count[v] != 0:
        found[cuda.atomic.add(count, 0, 1)] = v


@cuda.jit(cache=_CACHE)
def gather_seed_sums(picked, weight_sum, hit_count, sums, hits):
    """The accumulators of the seed voxels only."""
    s = cuda.grid(1)
    if s < picked.shape[0]:
        sums[s] = weight_sum[picked[s]]
        hits[s] = hit_count[picked[s]]


# --------------------------------------------------------------------------------------------------------- shading


@cuda.jit(cache=_CACHE)
def gather_corner_radiance(dist, voxels, intensity, radiance, reached):
    """I·exp(−D) at the sampler's corner voxels, ``(C, U)``, and whether each is reached."""
    u = cuda.grid(1)
    if u >= voxels.shape[0]:
        return
    v = voxels[u]
    reached[u] = 1 if math.isfinite(dist[0, v]) else 0
    for c in range(dist.shape[0]):
        radiance[c, u] = intensity[c] * math.exp(-dist[c, v])


@cuda.jit(cache=_CACHE)
def gather_reached(dist, voxels, out):
    """``out[c, p]`` = 1 where D of channel c is finite at ``voxels[p]``, else 0."""
    p = cuda.grid(1)
    if p >= voxels.shape[0]:
        return
    for c in range(dist.shape[0]):
        out[c, p] = 1 if math.isfinite(dist[c, voxels[p]]) else 0


@cuda.jit(cache=_CACHE)
def weighted_corners(radiance, reached, corner, weight, out, missing):
    """Each point's trilinear mean over its reached corners (:func:`sss_core.shading.radiance._weighted_corners`)."""
    p = cuda.grid(1)
    if p >= corner.shape[0]:
        return
    n_channels = radiance.shape[0]
    total_w = 0.0
    for c in range(n_channels):
        out[p, c] = 0.0
    for slot in range(8):
        u = corner[p, slot]
        if u < 0 or reached[u] == 0:
            continue
        w = weight[p, slot]
        total_w += w
        for c in range(n_channels):
            out[p, c] += w * radiance[c, u]
    if total_w > 1e-12:
        for c in range(n_channels):
            out[p, c] /= total_w
        missing[p] = 0
    else:
        missing[p] = 1
