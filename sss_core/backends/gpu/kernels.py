"""The Warp kernels of the ``gpu`` backend, written once for CUDA and Warp's CPU device.

Solver (:mod:`sss_core.backends.gpu.solver`): a label-correcting relaxation over
bricks of ``BRICK``³ voxels, as in the Fast Iterative Method. Every thread
owns one voxel v of an active brick and *pulls*: for each stencil edge (u, v)
whose crossed voxels are occupied (:func:`sss_core.solver.graph.edge_clearance`) it
tries D_c(u) + h·|o|·(κ_c(u) + κ_c(v))/2 for all channels c and keeps the
smallest, with u as predecessor. Only v's thread writes v, so D and its
predecessor always agree; a read of a neighbour that another thread is
lowering sees the old or the new value, both upper bounds, and a brick that
changed activates itself and its 26 neighbouring bricks for the next round
(the 290 stencil reaches 3 voxels, less than a brick). When a round changes
nothing, every voxel satisfies D(v) = min over edges of D(u) + c(u, v) with
its seeds' values as upper bounds: the fixed point of the Bellman equations,
which for non-negative edge costs is exactly the shortest-path solution, with
the same sums as Dijkstra along the same paths.

Voxelization and the shadow map use Warp's BVH ray queries on a float32
copy of the mesh (:mod:`sss_core.backends.gpu.geometry`); seeds and shading read the
maps in float64 as the numba stages do.
"""

# No "from __future__ import annotations": Warp reads the kernels' annotations as objects. A variable a dynamic
# loop changes is declared as wp.int32(0), not 0: Warp keeps a bare literal constant (and ruff rewrites int(0) to 0).
import warp as wp

#: Voxels along a brick's side, and in a brick.
BRICK = wp.constant(8)
BRICK_VOXELS = wp.constant(512)


@wp.func
def _brick_of(x: int, y: int, z: int, bricks_y: int, bricks_z: int) -> int:
    return ((x // BRICK) * bricks_y + y // BRICK) * bricks_z + z // BRICK


@wp.kernel
def place_seeds(
    seed_index: wp.array(dtype=wp.int32),
    seed_depth: wp.array2d(dtype=wp.float64),
    ny: int,
    nz: int,
    bricks_y: int,
    bricks_z: int,
    dist: wp.array2d(dtype=wp.float64),
    changed: wp.array(dtype=wp.int32),
):
    """D at each (unique) seed voxel from its super-source edge; its brick starts active."""
    s = wp.tid()
    v = seed_index[s]
    for c in range(dist.shape[0]):
        dist[c, v] = seed_depth[s, c]
    x = v // (ny * nz)
    y = (v // nz) % ny
    z = v % nz
    changed[_brick_of(x, y, z, bricks_y, bricks_z)] = 1


@wp.kernel
def mark_occupied_bricks(
    occupancy: wp.array(dtype=wp.uint8),
    ny: int,
    nz: int,
    bricks_y: int,
    bricks_z: int,
    has_voxels: wp.array(dtype=wp.int32),
):
    """has_voxels[b] = 1 for each brick holding an occupied voxel (zeros on entry)."""
    v = wp.tid()
    if occupancy[v] != wp.uint8(0):
        has_voxels[_brick_of(v // (ny * nz), (v // nz) % ny, v % nz, bricks_y, bricks_z)] = 1


@wp.kernel
def relax_active_bricks(
    active: wp.array(dtype=wp.int32),
    occupancy: wp.array(dtype=wp.uint8),
    kappa: wp.array2d(dtype=wp.float64),
    uniform_kappa: int,
    offsets: wp.array(dtype=wp.vec3i),
    lengths: wp.array(dtype=wp.float64),
    crossed_start: wp.array(dtype=wp.int32),
    crossed: wp.array(dtype=wp.vec3i),
    nx: int,
    ny: int,
    nz: int,
    bricks_y: int,
    bricks_z: int,
    dist: wp.array2d(dtype=wp.float64),
    pred: wp.array2d(dtype=wp.int32),
    changed: wp.array(dtype=wp.int32),
):
    """One pull relaxation of every voxel of the active bricks (see the module doc)."""
    tid = wp.tid()
    brick = active[tid // BRICK_VOXELS]
    local = tid % BRICK_VOXELS
    bz = brick % bricks_z
    by = (brick // bricks_z) % bricks_y
    bx = brick // (bricks_z * bricks_y)
    x = bx * BRICK + local // (BRICK * BRICK)
    y = by * BRICK + (local // BRICK) % BRICK
    z = bz * BRICK + local % BRICK
    if x >= nx or y >= ny or z >= nz:
        return
    v = (x * ny + y) * nz + z
    if occupancy[v] == wp.uint8(0):
        return
    improved = wp.int32(0)
    for k in range(offsets.shape[0]):
        o = offsets[k]
        ux = x + o[0]
        uy = y + o[1]
        uz = z + o[2]
        if ux < 0 or uy < 0 or uz < 0 or ux >= nx or uy >= ny or uz >= nz:
            continue
        u = (ux * ny + uy) * nz + uz
        if occupancy[u] == wp.uint8(0):
            continue
        clear = wp.int32(1)
        # The crossed voxels lie in the box spanned by v and u, so inside the grid.
        for m in range(crossed_start[k], crossed_start[k + 1]):
            step = crossed[m]
            if occupancy[((x + step[0]) * ny + y + step[1]) * nz + z + step[2]] == wp.uint8(0):
                clear = 0
                break
        if clear == 0:
            continue
        for c in range(dist.shape[0]):
            k_u = kappa[c, 0]
            k_v = kappa[c, 0]
            if uniform_kappa == 0:
                k_u = kappa[c, u]
                k_v = kappa[c, v]
            candidate = dist[c, u] + lengths[k] * (k_u + k_v) * wp.float64(0.5)
            if candidate < dist[c, v]:
                dist[c, v] = candidate
                pred[c, v] = u
                improved = 1
    if improved != 0:
        changed[brick] = 1


@wp.kernel
def mark_next_bricks(
    changed: wp.array(dtype=wp.int32),
    has_voxels: wp.array(dtype=wp.int32),
    bricks_x: int,
    bricks_y: int,
    bricks_z: int,
    flags: wp.array(dtype=wp.int32),
):
    """flags[b] = 1 for an occupied brick b next to (or being) a brick that changed."""
    b = wp.tid()
    flag = wp.int32(0)
    if has_voxels[b] != 0:
        bz = b % bricks_z
        by = (b // bricks_z) % bricks_y
        bx = b // (bricks_z * bricks_y)
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    cx = bx + dx
                    cy = by + dy
                    cz = bz + dz
                    if cx >= 0 and cy >= 0 and cz >= 0 and cx < bricks_x and cy < bricks_y and cz < bricks_z:
                        if changed[(cx * bricks_y + cy) * bricks_z + cz] != 0:
                            flag = 1
    flags[b] = flag


@wp.kernel
def gather_flagged(
    flags: wp.array(dtype=wp.int32),
    positions: wp.array(dtype=wp.int32),
    out: wp.array(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
):
    """Compact the flagged indices (``positions``: the exclusive scan of ``flags``) and count them."""
    i = wp.tid()
    if flags[i] != 0:
        out[positions[i]] = i
    if i == flags.shape[0] - 1:
        count[0] = positions[i] + flags[i]


@wp.kernel
def voxelize_columns(
    mesh: wp.uint64,
    origin: wp.vec3,
    voxel_size: float,
    inside: wp.array3d(dtype=wp.uint8),
    odd: wp.array2d(dtype=wp.int32),
):
    """Parity of the surface crossings below each voxel centre of column (i, j), by repeated ray queries.

    A ray up the column's centre line finds the next crossing, toggles the
    first centre at or above it (as the numba ``scan`` voxelizer does) and goes
    on from just past it, so two triangles meeting on the ray at one point
    count once. A column with an odd number of crossings (the ray grazed a
    fold, or slipped between two triangles in float32) is flagged for the
    winding-number kernel.
    """
    i, j = wp.tid()
    nz = inside.shape[2]
    x = origin[0] + float(i) * voxel_size + voxel_size * 1.37e-5
    y = origin[1] + float(j) * voxel_size + voxel_size * 2.71e-5
    z = origin[2] - voxel_size
    top = origin[2] + float(nz) * voxel_size
    step = voxel_size * 1.0e-3
    direction = wp.vec3(0.0, 0.0, 1.0)
    crossings = wp.int32(0)
    while z < top and crossings < 4 * nz:
        query = wp.mesh_query_ray(mesh, wp.vec3(x, y, z), direction, top - z)
        if not query.result:
            break
        hit = z + query.t
        k = wp.max(int(wp.ceil((hit - origin[2]) / voxel_size)), 0)
        if k < nz:
            inside[i, j, k] = inside[i, j, k] ^ wp.uint8(1)
        crossings += 1
        z = hit + step
    running = wp.uint8(0)
    for k in range(nz):
        running = running ^ inside[i, j, k]
        inside[i, j, k] = running
    odd[i, j] = crossings % 2


@wp.kernel
def voxelize_by_winding(
    mesh: wp.uint64,
    columns: wp.array(dtype=wp.vec2i),
    origin: wp.vec3,
    voxel_size: float,
    inside: wp.array3d(dtype=wp.uint8),
):
    """Inside by the generalized winding number, for the voxels of the columns the ray parity could not settle."""
    c, k = wp.tid()
    column = columns[c]
    point = origin + wp.vec3(float(column[0]), float(column[1]), float(k)) * voxel_size
    query = wp.mesh_query_point_sign_winding_number(mesh, point, 1.0e9, 2.0, 0.5)
    value = wp.uint8(0)
    if query.result and query.sign < 0.0:
        value = wp.uint8(1)
    inside[column[0], column[1], k] = value


@wp.kernel
def trace_shadow_map(
    mesh: wp.uint64,
    normals: wp.array(dtype=wp.vec3d),
    perspective: int,
    eye: wp.vec3d,
    u: wp.vec3d,
    v: wp.vec3d,
    w: wp.vec3d,
    scale: wp.float64,
    max_t: float,
    data: wp.array3d(dtype=wp.float32),
    distance: wp.array2d(dtype=wp.float32),
):
    """The reflective shadow map, one ray per pixel centre (the rays of :func:`sss_core.lighting.shadow_raster._shade_shadow_map`)."""
    row, col = wp.tid()
    n = data.shape[0]
    one = wp.float64(1.0)
    half = wp.float64(0.5)
    px = (wp.float64(col) + half) / wp.float64(n) * wp.float64(2.0) - one
    py = (wp.float64(n - 1 - row) + half) / wp.float64(n) * wp.float64(2.0) - one
    start = eye + (u * px + v * py) * scale
    direction = w
    if perspective != 0:
        start = eye
        direction = wp.normalize(w + (u * px + v * py) * scale)
    query = wp.mesh_query_ray(mesh, wp.vec3(start), wp.vec3(direction), max_t)
    if not query.result:
        for ch in range(3):
            data[row, col, ch] = wp.nan
        data[row, col, 3] = 0.0
        distance[row, col] = wp.inf
        return
    t = wp.float64(query.t)
    hit = start + direction * t
    for ch in range(3):
        data[row, col, ch] = wp.float32(hit[ch])
    n_dot_l = -wp.dot(normals[query.face], direction)
    data[row, col, 3] = wp.float32(wp.max(n_dot_l, wp.float64(0.0)))
    distance[row, col] = wp.float32(t)


@wp.kernel
def bin_seed_hits(
    data: wp.array3d(dtype=wp.float32),
    point_light: int,
    eye: wp.vec3d,
    occupancy: wp.array3d(dtype=wp.uint8),
    origin: wp.vec3d,
    voxel_size: wp.float64,
    weight_sum: wp.array(dtype=wp.float64),
    hit_count: wp.array(dtype=wp.int32),
):
    """Add each lit pixel's N·L (÷ r² for a point light) to its voxel, or the nearest occupied one of its 3×3×3 block.

    The rule of :func:`sss_core.lighting.seeds._bin_hits`, in a dense accumulator.
    """
    row, col = wp.tid()
    n_dot_l = data[row, col, 3]
    if not (n_dot_l > 0.0):
        return
    nx = occupancy.shape[0]
    ny = occupancy.shape[1]
    nz = occupancy.shape[2]
    x = wp.float64(data[row, col, 0])
    y = wp.float64(data[row, col, 1])
    z = wp.float64(data[row, col, 2])
    weight = wp.float64(n_dot_l)
    if point_light != 0:
        weight = weight / ((x - eye[0]) * (x - eye[0]) + (y - eye[1]) * (y - eye[1]) + (z - eye[2]) * (z - eye[2]))
    fx = (x - origin[0]) / voxel_size
    fy = (y - origin[1]) / voxel_size
    fz = (z - origin[2]) / voxel_size
    half = wp.float64(0.5)
    i = wp.min(wp.max(int(wp.floor(fx + half)), 1), nx - 2)
    j = wp.min(wp.max(int(wp.floor(fy + half)), 1), ny - 2)
    k = wp.min(wp.max(int(wp.floor(fz + half)), 1), nz - 2)
    if occupancy[i, j, k] == wp.uint8(0):
        best = wp.float64(1.0e300)
        bi = wp.int32(-1)
        bj = wp.int32(-1)
        bk = wp.int32(-1)
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    if occupancy[i + di, j + dj, k + dk] != wp.uint8(0):
                        ex = wp.float64(i + di) - fx
                        ey = wp.float64(j + dj) - fy
                        ez = wp.float64(k + dk) - fz
                        d2 = ex * ex + ey * ey + ez * ez
                        if d2 < best:
                            best = d2
                            bi = i + di
                            bj = j + dj
                            bk = k + dk
        if bi < 0:
            return
        i = bi
        j = bj
        k = bk
    linear = (i * ny + j) * nz + k
    wp.atomic_add(weight_sum, linear, weight)
    wp.atomic_add(hit_count, linear, 1)


@wp.kernel
def seed_flags(hit_count: wp.array(dtype=wp.int32), flags: wp.array(dtype=wp.int32)):
    """1 where a voxel holds a hit."""
    i = wp.tid()
    flags[i] = wp.min(hit_count[i], 1)


@wp.kernel
def gather_seed_sums(
    picked: wp.array(dtype=wp.int32),
    weight_sum: wp.array(dtype=wp.float64),
    hit_count: wp.array(dtype=wp.int32),
    sums: wp.array(dtype=wp.float64),
    hits: wp.array(dtype=wp.int32),
):
    """The accumulators of the seed voxels only."""
    s = wp.tid()
    sums[s] = weight_sum[picked[s]]
    hits[s] = hit_count[picked[s]]


@wp.kernel
def shade_vertices(
    points: wp.array(dtype=wp.vec3d),
    dist: wp.array2d(dtype=wp.float64),
    occupancy: wp.array3d(dtype=wp.uint8),
    origin: wp.vec3d,
    voxel_size: wp.float64,
    intensity: wp.array(dtype=wp.float64),
    out: wp.array2d(dtype=wp.float64),
    missing: wp.array(dtype=wp.int32),
):
    """Trilinear I·exp(−D) over the reached occupied corners, else the nearest reached centre within two voxels.

    The rule of :func:`sss_core.shading.radiance.vertex_radiance`; ``missing`` marks the vertices that found neither.
    """
    p = wp.tid()
    nx = occupancy.shape[0]
    ny = occupancy.shape[1]
    nz = occupancy.shape[2]
    n_channels = dist.shape[0]
    zero = wp.float64(0.0)
    one = wp.float64(1.0)
    fx = (points[p][0] - origin[0]) / voxel_size
    fy = (points[p][1] - origin[1]) / voxel_size
    fz = (points[p][2] - origin[2]) / voxel_size
    i0 = wp.min(wp.max(int(wp.floor(fx)), 0), nx - 2)
    j0 = wp.min(wp.max(int(wp.floor(fy)), 0), ny - 2)
    k0 = wp.min(wp.max(int(wp.floor(fz)), 0), nz - 2)
    tx = wp.min(wp.max(fx - wp.float64(i0), zero), one)
    ty = wp.min(wp.max(fy - wp.float64(j0), zero), one)
    tz = wp.min(wp.max(fz - wp.float64(k0), zero), one)
    total_w = zero
    for c in range(n_channels):
        out[p, c] = zero
    for di in range(2):
        wx = one - tx
        if di == 1:
            wx = tx
        for dj in range(2):
            wy = one - ty
            if dj == 1:
                wy = ty
            for dk in range(2):
                wz = one - tz
                if dk == 1:
                    wz = tz
                i = i0 + di
                j = j0 + dj
                k = k0 + dk
                linear = (i * ny + j) * nz + k
                if occupancy[i, j, k] == wp.uint8(0) or not wp.isfinite(dist[0, linear]):
                    continue
                weight = wx * wy * wz
                total_w += weight
                for c in range(n_channels):
                    out[p, c] = out[p, c] + weight * intensity[c] * wp.exp(-dist[c, linear])
    if total_w > wp.float64(1.0e-12):
        for c in range(n_channels):
            out[p, c] = out[p, c] / total_w
        return
    best = wp.float64(1.0e300)
    found = wp.int32(-1)
    half = wp.float64(0.5)
    ic = int(wp.floor(fx + half))
    jc = int(wp.floor(fy + half))
    kc = int(wp.floor(fz + half))
    for i in range(wp.max(ic - 2, 0), wp.min(ic + 3, nx)):
        for j in range(wp.max(jc - 2, 0), wp.min(jc + 3, ny)):
            for k in range(wp.max(kc - 2, 0), wp.min(kc + 3, nz)):
                linear = (i * ny + j) * nz + k
                if occupancy[i, j, k] != wp.uint8(0) and wp.isfinite(dist[0, linear]):
                    ex = wp.float64(i) - fx
                    ey = wp.float64(j) - fy
                    ez = wp.float64(k) - fz
                    d2 = ex * ex + ey * ey + ez * ez
                    if d2 < best:
                        best = d2
                        found = linear
    if found >= 0:
        for c in range(n_channels):
            out[p, c] = intensity[c] * wp.exp(-dist[c, found])
    else:
        missing[p] = 1
