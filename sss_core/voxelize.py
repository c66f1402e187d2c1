"""Solid voxelization of a closed mesh with Open3D ray casting.

The grid has ``resolution`` voxels along the mesh's longest side plus one empty
voxel of padding on every side; a voxel is occupied when its centre is inside
the mesh. Two ways are offered:

``parity`` (default)
    One ray along each grid column in each of the three axis directions. Along
    a column, a voxel centre is inside when an odd number of surface crossings
    lie before it. The three axis votes are combined by majority, which removes
    the stray columns a ray grazing an edge or vertex would otherwise leave.
    About ``3 R²`` rays.
``occupancy``
    Open3D's ``RaycastingScene.compute_occupancy`` for every voxel centre
    (several random rays per point, majority vote): as robust, but ``R³`` queries.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.mesh import Mesh

MIN_RESOLUTION = 8
MAX_RESOLUTION = 512

VoxelizeMethod = Literal["parity", "occupancy"]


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
    mesh: Mesh, *, resolution: int = 128, method: VoxelizeMethod = "parity", voxel_size: float | None = None
) -> VoxelGrid:
    """Voxelize a closed mesh as a solid.

    Parameters
    ----------
    mesh : Mesh
        A closed, outward-oriented mesh in mm.
    resolution : int, default: 128
        Voxels along the longest bounding-box side, 8 to 512.
    method : {"parity", "occupancy"}, default: "parity"
        See the module documentation.
    voxel_size : float, optional
        The voxel size in mm instead of longest side / ``resolution`` (see
        :func:`grid_for_mesh`); an animation passes its rest pose's.

    Examples
    --------
    >>> from sss_core.data import load_box
    >>> from sss_core.voxelize import solid_voxelize
    >>> grid = solid_voxelize(load_box(), resolution=8)
    >>> grid.shape, grid.n_occupied
    ((10, 10, 10), 512)
    """
    origin, h, shape = grid_for_mesh(mesh, resolution, voxel_size=voxel_size)
    scene = _raycasting_scene(mesh)
    if method == "parity":
        votes = sum(_parity_along(scene, origin, h, shape, axis).astype(np.uint8) for axis in range(3))
        occupancy = np.asarray(votes) >= 2
    elif method == "occupancy":

        ijk = np.indices(shape).reshape(3, -1).T
        centres = (origin + ijk * h).astype(np.float32)
        occ = scene.compute_occupancy(o3d_tensor(centres), nsamples=3)  # type: ignore[attr-defined]
        occupancy = occ.numpy().astype(bool).reshape(shape)
    else:
        raise SSSInputError(f"Unknown voxelization method '{method}'; use 'parity' or 'occupancy'.")
    occupancy[[0, -1], :, :] = False
    occupancy[:, [0, -1], :] = False
    occupancy[:, :, [0, -1]] = False
    if not occupancy.any():
        raise SSSInputError(
            f"No voxel centre of '{mesh.name}' is inside the mesh at resolution {resolution}; the mesh may be open "
            "or too thin, so raise the resolution or repair the mesh."
        )
    return VoxelGrid(occupancy, origin, h)
