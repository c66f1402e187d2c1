"""Solid voxelization of a closed mesh: scan conversion, or Open3D ray casting.

The grid has ``resolution`` voxels along the mesh's longest side plus one empty
voxel of padding on every side; a voxel is occupied when its centre is inside
the mesh. Three ways are offered:

``scan`` (default)
    Exact parity by scan conversion, in one numba pass over the triangles. For
    every triangle, the grid columns along z whose centre line (x_i, y_j)
    crosses it are found from its three edge functions in the xy plane, and the
    crossing height z toggles the first voxel centre at or above it; a running
    XOR up each column then marks the centres with an odd number of crossings
    below them. Each edge function is evaluated in one canonical vertex order
    (from the end with the smaller (x, y), lexicographically) and negated for
    the other direction, so the two triangles sharing an edge always see a
    column on opposite sides of it, even when they do not share its vertices'
    indices (an unwelded mesh); a column exactly on an edge or vertex is
    placed by simulation of simplicity (as if moved by (ε, ε²)), so it crosses
    exactly one triangle of a closed surface there, or two at a silhouette
    fold (no change). Along a column the
    parity of a closed mesh is then exact up to float64 rounding of the
    crossing height (centres within ~1e-12 voxel of the surface). Cost is
    about one triangle setup per face plus one XOR per voxel of the columns
    the mesh covers: a few ms at R = 128.
``parity``
    Open3D: one float32 ray along each grid column in each of the three axis
    directions. Along a column, a voxel centre is inside when an odd number of
    surface crossings lie before it. The three axis votes are combined by majority, which removes
    the stray columns a ray grazing an edge or vertex would otherwise leave.
    About ``3 R²`` rays.
``occupancy``
    Open3D's ``RaycastingScene.compute_occupancy`` for every voxel centre
    (several random rays per point, majority vote): as robust, but ``R³`` queries.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.edge_functions import canonical_edge_of, edge_side_of
from sss_core.geometry.mesh import Mesh

MIN_RESOLUTION = 8
MAX_RESOLUTION = 512

VoxelizeMethod = Literal["scan", "parity", "occupancy"]


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """An occupancy grid in millimetres.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool, True where the voxel centre is inside the mesh.
        The outermost layer is always empty (padding).
    origin : numpy.ndarray
        Centre of voxel ``(0, 0, 0)`` in mm.
    voxel_size : float
        Edge length h of a voxel in mm.
    """

    occupancy: NDArray[np.bool_]
    origin: NDArray[np.float64]
    voxel_size: float

    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape ``(nx, ny, nz)``, padding included."""
        nx, ny, nz = self.occupancy.shape
        return int(nx), int(ny), int(nz)

    @property
    def n_occupied(self) -> int:
        """Number of occupied voxels."""
        return int(np.count_nonzero(self.occupancy))

    def centres(self, linear_index: NDArray[np.integer]) -> NDArray[np.float64]:
        """Centres in mm of voxels given by C-order linear indices, ``(k, 3)``."""
        ijk = np.stack(np.unravel_index(np.asarray(linear_index), self.shape), axis=-1)
        return self.origin + ijk * self.voxel_size

    def voxel_of(self, points: NDArray[np.floating]) -> NDArray[np.int64]:
        """Integer voxel coordinates ``(k, 3)`` of the voxels containing points, clipped to the grid."""
        ijk = np.floor((np.asarray(points) - self.origin) / self.voxel_size + 0.5).astype(np.int64)
        return np.clip(ijk, 0, np.asarray(self.shape) - 1)


def grid_for_mesh(
    mesh: Mesh, resolution: int, *, voxel_size: float | None = None
) -> tuple[NDArray[np.float64], float, tuple[int, int, int]]:
    """Origin, voxel size and shape of the padded grid for a mesh at a resolution.

    ``voxel_size`` (mm), when given, replaces longest side / ``resolution``: an
    animation keeps its rest pose's voxel size on every frame, so the grid's
    shape follows the deformed mesh's bounding box instead.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.voxelize import grid_for_mesh
    >>> origin, h, shape = grid_for_mesh(load_box(), 8)
    >>> h, shape
    (0.125, (10, 10, 10))
    """
    if not isinstance(resolution, (int, np.integer)) or not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise SSSInputError(
            f"The resolution must be a whole number from {MIN_RESOLUTION} to {MAX_RESOLUTION} voxels along the "
            f"longest side; got {resolution}."
        )
    lower, upper = mesh.bounds
    extent = upper - lower
    if voxel_size is None:
        h = float(extent.max()) / int(resolution)
    elif not np.isfinite(voxel_size) or voxel_size <= 0:
        raise SSSInputError(f"The voxel size must be a positive number of millimetres; got {voxel_size}.")
    else:
        h = float(voxel_size)
        if float(extent.max()) / h > 2 * MAX_RESOLUTION:
            raise SSSInputError(
                f"A voxel size of {h:.4g} mm puts {float(extent.max()) / h:.0f} voxels along the longest side of "
                f"'{mesh.name}', more than {2 * MAX_RESOLUTION}; use larger voxels or a smaller deformation."
            )
    counts = np.maximum(np.ceil(extent / h - 1e-9).astype(np.int64), 1) + 2
    centre = (lower + upper) / 2.0
    origin = centre - (counts - 1) / 2.0 * h
    return origin, h, (int(counts[0]), int(counts[1]), int(counts[2]))


def o3d_tensor(array: NDArray[Any]) -> Any:
    """An Open3D tensor sharing a numpy array's values (Open3D's stubs only list the dtype/device form)."""
    import open3d as o3d

    return o3d.core.Tensor(array)  # type: ignore[call-overload]


def _raycasting_scene(mesh: Mesh) -> object:
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d_tensor(mesh.vertices.astype(np.float32)), o3d_tensor(mesh.faces.astype(np.uint32)))
    return scene


def ray_hit_distances(mesh: Mesh, origins: NDArray[np.floating], directions: NDArray[np.floating]) -> NDArray[np.float64]:
    """Distance along each ray to its first hit on the mesh, ``inf`` where it misses (Open3D's ray casting).

    ``directions`` must be unit vectors, so the distance is in the mesh's units.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.voxelize import ray_hit_distances
    >>> ray_hit_distances(load_box(), np.array([[0.0, 0.0, -5.0]]), np.array([[0.0, 0.0, 1.0]])).round(3)
    array([4.5])
    """
    import open3d as o3d

    rays = np.concatenate([np.asarray(origins, np.float32), np.asarray(directions, np.float32)], axis=1)
    hits = _raycasting_scene(mesh).cast_rays(o3d.core.Tensor(rays))  # type: ignore[attr-defined,call-overload]
    return np.asarray(hits["t_hit"].numpy(), dtype=np.float64)


@numba.njit(cache=True, nogil=True, inline="always")
def canonical_edge(
    screen: NDArray[np.float64], p: int, q: int
) -> tuple[float, float, float, float, float, float]:
    """Start, step, orientation and tie sign of edge p→q, from its end with the smaller (x, y).

    Returns ``(x0, y0, dx, dy, flip, tie)``: the edge function at (x, y) is
    ``flip · (dx (y − y0) − dy (x − x0))``, and ``tie`` is its sign for a
    point exactly on the edge (simulation of simplicity), already multiplied by
    ``flip``; 0 for an edge seen end-on. The scan voxelizer and the shadow-map
    raster both use it, so a column or pixel centre on a shared edge belongs to
    exactly one of its triangles in both.
    """
    return canonical_edge_of(screen[p, 0], screen[p, 1], screen[q, 0], screen[q, 1])


@numba.njit(cache=True, nogil=True, inline="always")
def _edge_side(
    uv: NDArray[np.float64], p: int, q: int, x: float, y: float
) -> tuple[float, int]:
    """Edge function of the directed edge p→q at column (x, y) and its sign with ties broken.

    The value is twice the signed area of (p, q, column) in the xy plane. It is
    computed from the end with the smaller (x, y) (lexicographic, so it
    depends on the edge's coordinates only) and negated for the other
    direction, so both triangles of a shared edge get exactly opposite values. A zero value takes
    the sign the column would have after a move by (ε, ε²) (simulation of
    simplicity); 0 only for an edge that projects to a point.
    """
    return edge_side_of(uv[p, 0], uv[p, 1], uv[q, 0], uv[q, 1], x, y)


@numba.njit(cache=True, nogil=True)
def _scan_parity(uvw: NDArray[np.float64], faces: NDArray[np.int64], inside: NDArray[np.uint8]) -> None:
    """Fill ``inside`` (zeros on entry, ``(nx, ny, nz)``) with the parity of crossings below each centre.

    ``uvw`` holds the vertices in voxel units, voxel (i, j, k)'s centre at (i, j, k).
    """
    nx, ny, nz = inside.shape
    touched = np.zeros((nx, ny), dtype=np.bool_)
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        lo_x = min(uvw[a, 0], uvw[b, 0], uvw[c, 0])
        hi_x = max(uvw[a, 0], uvw[b, 0], uvw[c, 0])
        lo_y = min(uvw[a, 1], uvw[b, 1], uvw[c, 1])
        hi_y = max(uvw[a, 1], uvw[b, 1], uvw[c, 1])
        # Inclusive bounds: a column on the box's edge may still belong to the triangle by the tie rule.
        i_lo, i_hi = max(int(np.ceil(lo_x)), 0), min(int(np.floor(hi_x)), nx - 1)
        j_lo, j_hi = max(int(np.ceil(lo_y)), 0), min(int(np.floor(hi_y)), ny - 1)
        for i in range(i_lo, i_hi + 1):
            x = float(i)
            for j in range(j_lo, j_hi + 1):
                y = float(j)
                w_a, s_a = _edge_side(uvw, b, c, x, y)
                if s_a == 0:
                    continue
                w_b, s_b = _edge_side(uvw, c, a, x, y)
                if s_b != s_a:
                    continue
                w_c, s_c = _edge_side(uvw, a, b, x, y)
                if s_c != s_a:
                    continue
                total = w_a + w_b + w_c
                if total == 0.0:
                    continue  # only for a triangle with no area in xy, which the signs already exclude
                z = (w_a * uvw[a, 2] + w_b * uvw[b, 2] + w_c * uvw[c, 2]) / total
                # The crossing toggles every centre at or above it (as the ray parity does).
                k = max(int(np.ceil(z)), 0)
                if k < nz:
                    inside[i, j, k] ^= 1
                    touched[i, j] = True
    for i in range(nx):
        for j in range(ny):
            if touched[i, j]:
                running = np.uint8(0)
                for k in range(nz):
                    running ^= inside[i, j, k]
                    inside[i, j, k] = running


def scan_voxelize_occupancy(
    mesh: Mesh, origin: NDArray[np.float64], voxel_size: float, shape: tuple[int, int, int]
) -> NDArray[np.bool_]:
    """Occupancy of the voxel centres of a grid by exact parity scan conversion (see the module doc).

    Parameters
    ----------
    mesh : Mesh
        A closed mesh in mm (its orientation does not matter).
    origin : numpy.ndarray
        Centre of voxel ``(0, 0, 0)`` in mm.
    voxel_size : float
        Voxel edge length in mm.
    shape : tuple of int
        Grid shape ``(nx, ny, nz)``.

    Returns
    -------
    numpy.ndarray
        ``(nx, ny, nz)`` bool, True where the centre has an odd number of surface crossings below it.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.voxelize import scan_voxelize_occupancy
    >>> inside = scan_voxelize_occupancy(load_box(), np.full(3, -0.75), 0.5, (4, 4, 4))
    >>> int(inside.sum()), bool(inside[1:3, 1:3, 1:3].all())
    (8, True)
    """
    # One transform per vertex, so triangles sharing a vertex see bit-identical coordinates.
    uvw = (np.asarray(mesh.vertices, dtype=np.float64) - np.asarray(origin, dtype=np.float64)) / float(voxel_size)
    inside = np.zeros(shape, dtype=np.uint8)
    _scan_parity(np.ascontiguousarray(uvw), np.ascontiguousarray(mesh.faces, dtype=np.int64), inside)
    return inside.view(np.bool_)


def _parity_along(scene: object, origin: NDArray[np.float64], h: float, shape: tuple[int, int, int], axis: int) -> NDArray[np.bool_]:

    others = [a for a in range(3) if a != axis]
    na, nb, nc = shape[others[0]], shape[others[1]], shape[axis]
    ia, ib = np.meshgrid(np.arange(na), np.arange(nb), indexing="ij")
    # A tiny irrational shift keeps rays off the edges and vertices of meshes that are aligned with the grid.
    jitter = h * np.array([1.37e-5, 2.71e-5])
    start = np.zeros((na * nb, 3))
    start[:, others[0]] = origin[others[0]] + ia.ravel() * h + jitter[0]
    start[:, others[1]] = origin[others[1]] + ib.ravel() * h + jitter[1]
    start[:, axis] = origin[axis] - h
    direction = np.zeros_like(start)
    direction[:, axis] = 1.0
    rays = o3d_tensor(np.concatenate([start, direction], axis=1).astype(np.float32))
    hits = scene.list_intersections(rays)  # type: ignore[attr-defined]
    splits = hits["ray_splits"].numpy()
    t_hit = hits["t_hit"].numpy().astype(np.float64)
    ray_of_hit = np.repeat(np.arange(na * nb), np.diff(splits))
    # Voxel k along the column has its centre at t = (k + 1) h; a crossing at t toggles every k with centre beyond t.
    first_after = np.clip(np.ceil(t_hit / h - 1.0).astype(np.int64), 0, nc)
    toggles = np.zeros((na * nb, nc + 1), dtype=np.int32)
    np.add.at(toggles, (ray_of_hit, first_after), 1)
    inside = (np.cumsum(toggles[:, :nc], axis=1) % 2).astype(bool).reshape(na, nb, nc)
    order = np.argsort([others[0], others[1], axis])
    return np.transpose(inside, order)


def solid_voxelize(
    mesh: Mesh, *, resolution: int = 128, method: VoxelizeMethod = "scan", voxel_size: float | None = None
) -> VoxelGrid:
    """Voxelize a closed mesh as a solid.

    Parameters
    ----------
    mesh : Mesh
        A closed, outward-oriented mesh in mm.
    resolution : int, default: 128
        Voxels along the longest bounding-box side, 8 to 512.
    method : {"scan", "parity", "occupancy"}, default: "scan"
        See the module documentation.
    voxel_size : float, optional
        The voxel size in mm instead of longest side / ``resolution`` (see
        :func:`grid_for_mesh`); an animation passes its rest pose's.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.voxelize import solid_voxelize
    >>> grid = solid_voxelize(load_box(), resolution=8)
    >>> grid.shape, grid.n_occupied
    ((10, 10, 10), 512)
    """
    origin, h, shape = grid_for_mesh(mesh, resolution, voxel_size=voxel_size)
    if method == "scan":
        occupancy = scan_voxelize_occupancy(mesh, origin, h, shape)
    elif method == "parity":
        scene = _raycasting_scene(mesh)
        votes = sum(_parity_along(scene, origin, h, shape, axis).astype(np.uint8) for axis in range(3))
        occupancy = np.asarray(votes) >= 2
    elif method == "occupancy":
        scene = _raycasting_scene(mesh)
        ijk = np.indices(shape).reshape(3, -1).T
        centres = (origin + ijk * h).astype(np.float32)
        occ = scene.compute_occupancy(o3d_tensor(centres), nsamples=3)  # type: ignore[attr-defined]
        occupancy = occ.numpy().astype(bool).reshape(shape)
    else:
        raise SSSInputError(f"Unknown voxelization method '{method}'; use 'scan', 'parity' or 'occupancy'.")
    occupancy[[0, -1], :, :] = False
    occupancy[:, [0, -1], :] = False
    occupancy[:, :, [0, -1]] = False
    if not occupancy.any():
        raise SSSInputError(
            f"No voxel centre of '{mesh.name}' is inside the mesh at resolution {resolution}; the mesh may be open "
            "or too thin, so raise the resolution or repair the mesh."
        )
    return VoxelGrid(occupancy, origin, h)
