"""Voxelization, the reflective shadow map, seeds and vertex shading on a Warp device.

- :func:`voxelize_on_device`: the grid of :func:`sss_core.geometry.voxelize.grid_for_mesh`
  filled by ray parity up every column with Warp's BVH (``mesh_query_ray``),
  a column whose crossings do not pair up settled voxel by voxel by the
  generalized winding number (``mesh_query_point_sign_winding_number``).
  The mesh is float32 on the device, so a voxel centre within about 1e-5
  voxel of the surface may fall on the other side than the float64 ``scan``
  voxelizer puts it: the two grids agree except for such boundary voxels
  (none on the built-in models at the resolutions the tests use).
- :func:`shadow_map_on_device`: the same framing (:func:`sss_core.lighting.light.shadow_map_frame`),
  rays, positions and N·L as :func:`sss_core.lighting.light.render_shadow_map`, the
  first hit found by ``mesh_query_ray`` in float32 (positions to about 1e-6 of
  the object's size).
- :func:`seeds_on_device`: the rule of :func:`sss_core.lighting.seeds.seeds_from_shadow_map`
  with a dense per-voxel accumulator; from the same map, the same seed voxels
  and factors to rounding (the order of the atomic sums).
- :func:`vertex_radiance_on_device`: :func:`sss_core.shading.radiance.vertex_radiance`
  reading D on the device.

The grid, the map and D stay on the device; :class:`DeviceVoxelGrid` and
:class:`DeviceShadowMap` hold both forms (the small host copies the CPU
stages and the window read).
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.gpu.device import warp_device, warp_module
from sss_core.backends.gpu.solver import DeviceOpticalPaths
from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import VoxelGrid, grid_for_mesh
from sss_core.lighting.light import Light, ShadowMap, ShadowMapFrame, shadow_map_frame
from sss_core.lighting.seeds import Seeds
from sss_core.shading.radiance import vertex_radiance
from sss_core.solver.paths import OpticalPaths


def _kernels() -> Any:
    from sss_core.backends.gpu import kernels

    return kernels


#: What each mesh in use has on the device, dropped with the mesh: {(device, what): array or wp.Mesh}.
_ON_DEVICE: weakref.WeakKeyDictionary[Mesh, dict[tuple[str, str], Any]] = weakref.WeakKeyDictionary()


def device_mesh(mesh: Mesh, device: Any = None, *, winding_number: bool = False) -> Any:
    """The mesh as a ``wp.Mesh`` (float32) on the Warp device, built once per mesh.

    ``winding_number`` asks for the one that also answers winding-number
    queries, built only when a voxelization needs it (a column whose ray
    crossings do not pair up), since its extra data costs build time.
    """
    wp = warp_module()
    device = warp_device(device)
    held = _ON_DEVICE.setdefault(mesh, {})
    key = (str(device), "winding" if winding_number else "rays")
    if key not in held:
        points = wp.array(np.asarray(mesh.vertices, dtype=np.float32), dtype=wp.vec3, device=device)
        indices = wp.array(np.asarray(mesh.faces, dtype=np.int32).reshape(-1), dtype=wp.int32, device=device)
        held[key] = wp.Mesh(points=points, indices=indices, support_winding_number=winding_number)
    return held[key]


def _face_normals(mesh: Mesh, device: Any) -> Any:
    """The mesh's float64 face normals on the device (the CPU map's), uploaded once per mesh."""
    held = _ON_DEVICE.setdefault(mesh, {})
    key = (str(device), "normals")
    if key not in held:
        wp = warp_module()
        held[key] = wp.array(mesh.face_normals(), dtype=wp.vec3d, device=device)
    return held[key]


@dataclass(frozen=True, eq=False)
class DeviceVoxelGrid(VoxelGrid):
    """A :class:`~sss_core.geometry.voxelize.VoxelGrid` whose occupancy is also on the device (``(nx, ny, nz)`` uint8)."""

    device_occupancy: Any = None


def voxelize_on_device(mesh: Mesh, *, resolution: int = 128, voxel_size: float | None = None,
                       device: str | None = None) -> DeviceVoxelGrid:
    """Solid voxelization on the Warp device (see the module doc).

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.backends.gpu.geometry import voxelize_on_device
    >>> grid = voxelize_on_device(load_box(), resolution=8, device="cpu")  # Warp's CPU device: no GPU needed
    >>> grid.shape, grid.n_occupied
    ((10, 10, 10), 512)
    """
    wp, kernels = warp_module(), _kernels()
    device = warp_device(device)
    origin, h, shape = grid_for_mesh(mesh, resolution, voxel_size=voxel_size)
    wmesh = device_mesh(mesh, device)
    inside = wp.zeros(shape, dtype=wp.uint8, device=device)
    odd = wp.zeros(shape[:2], dtype=wp.int32, device=device)
    corner = wp.vec3(*(float(c) for c in origin))
    wp.launch(kernels.voxelize_columns, dim=shape[:2], device=device, inputs=[wmesh.id, corner, float(h), inside, odd])
    columns = np.argwhere(odd.numpy() != 0).astype(np.int32)
    if len(columns):
        wp.launch(kernels.voxelize_by_winding, dim=(len(columns), shape[2]), device=device,
                  inputs=[device_mesh(mesh, device, winding_number=True).id, wp.array(columns, dtype=wp.vec2i, device=device), corner, float(h), inside])
    # The outer layer is empty by construction, with no clearing: the outer columns' centre lines pass outside the
    # mesh's box, the bottom centres lie below its first crossing and the top ones above its last (where a column's
    # parity is back to 0), and the winding number is 0 outside.
    occupancy = inside.numpy().view(np.bool_)
    if not occupancy.any():
        raise SSSInputError(
            f"No voxel centre of '{mesh.name}' is inside the mesh at resolution {resolution}; the mesh may be open "
            "or too thin, so raise the resolution or repair the mesh."
        )
    return DeviceVoxelGrid(occupancy, origin, h, inside)


class DeviceShadowMap(ShadowMap):
    """A :class:`~sss_core.lighting.light.ShadowMap` kept on the device; ``data`` and ``distance`` are copied on first read."""

    def __init__(self, device_data: Any, device_distance: Any, frame: ShadowMapFrame) -> None:
        object.__setattr__(self, "device_data", device_data)
        object.__setattr__(self, "device_distance", device_distance)
        object.__setattr__(self, "frame", frame)

    device_data: Any
    device_distance: Any

    @functools.cached_property
    def data(self) -> NDArray[np.float32]:
        """``(H, W, 4)`` positions and N·L on the host."""
        return np.asarray(self.device_data.numpy(), dtype=np.float32)

    @functools.cached_property
    def distance(self) -> NDArray[np.float32]:
        """``(H, W)`` distances on the host."""
        return np.asarray(self.device_distance.numpy(), dtype=np.float32)


def shadow_map_on_device(mesh: Mesh, light: Light, *, resolution: int = 512,
                         device: str | None = None) -> DeviceShadowMap:
    """The reflective shadow map traced on the Warp device (see the module doc).

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.backends.gpu.geometry import shadow_map_on_device
    >>> from sss_core.lighting.light import Light
    >>> rsm = shadow_map_on_device(load_sphere(), Light(direction=(0, 0, 1)), resolution=32, device="cpu")
    >>> rsm.data.shape, bool(rsm.n_dot_l.max() > 0.99)
    ((32, 32, 4), True)
    """
    if not 4 <= int(resolution) <= 8192:
        raise SSSInputError(f"The shadow-map resolution must be 4 to 8192 pixels; got {resolution}.")
    wp, kernels = warp_module(), _kernels()
    device = warp_device(device)
    frame = shadow_map_frame(mesh, light, int(resolution))
    n = frame.resolution
    data = wp.empty((n, n, 4), dtype=wp.float32, device=device)
    distance = wp.empty((n, n), dtype=wp.float32, device=device)
    normals = _face_normals(mesh, device)
    reach = float(np.linalg.norm(frame.eye - frame.centre) + 2.0 * frame.radius) * 1.01
    wp.launch(kernels.trace_shadow_map, dim=(n, n), device=device,
              inputs=[device_mesh(mesh, device).id, normals, int(frame.kind == "point"), wp.vec3d(*frame.eye),
                      wp.vec3d(*frame.u), wp.vec3d(*frame.v), wp.vec3d(*frame.w), wp.float64(frame.scale), reach,
                      data, distance])
    return DeviceShadowMap(data, distance, frame)


def seeds_on_device(grid: VoxelGrid, shadow_map: ShadowMap, light: Light, *, device: str | None = None) -> Seeds:
    """Seed voxels and their irradiance from a shadow map, binned on the device (see the module doc).

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.backends.gpu.geometry import seeds_on_device, shadow_map_on_device, voxelize_on_device
    >>> from sss_core.lighting.light import Light
    >>> light = Light(direction=(0, 0, 1))
    >>> grid = voxelize_on_device(load_sphere(), resolution=12, device="cpu")
    >>> seeds = seeds_on_device(grid, shadow_map_on_device(load_sphere(), light, resolution=48, device="cpu"), light,
    ...                         device="cpu")
    >>> bool(len(seeds) > 0 and (seeds.factor <= 1).all())
    True
    """
    wp, kernels = warp_module(), _kernels()
    device = warp_device(device)
    shadow_map.frame.check_light(light)
    size = grid.occupancy.size
    data = getattr(shadow_map, "device_data", None)
    if data is None:
        data = wp.array(np.ascontiguousarray(shadow_map.data, dtype=np.float32), dtype=wp.float32, device=device)
    occupancy = getattr(grid, "device_occupancy", None)
    if occupancy is None:
        occupancy = wp.array(grid.occupancy.view(np.uint8), dtype=wp.uint8, device=device)
    weight_sum = wp.zeros(size, dtype=wp.float64, device=device)
    hit_count = wp.zeros(size, dtype=wp.int32, device=device)
    wp.launch(kernels.bin_seed_hits, dim=data.shape[:2], device=device,
              inputs=[data, int(light.kind == "point"), wp.vec3d(*shadow_map.frame.eye), occupancy,
                      wp.vec3d(*grid.origin), wp.float64(grid.voxel_size), weight_sum, hit_count])
    flags = wp.empty(size, dtype=wp.int32, device=device)
    wp.launch(kernels.seed_flags, dim=size, device=device, inputs=[hit_count, flags])
    positions = wp.empty(size, dtype=wp.int32, device=device)
    wp.utils.array_scan(flags, positions, inclusive=False)
    found = wp.empty(size, dtype=wp.int32, device=device)
    count = wp.zeros(1, dtype=wp.int32, device=device)
    wp.launch(kernels.gather_flagged, dim=size, device=device, inputs=[flags, positions, found, count])
    k = int(count.numpy()[0])
    voxel_index = found[:k].numpy().astype(np.int64)
    # Only the seeds' sums come back, not the grid-sized accumulators.
    picked = wp.array(voxel_index.astype(np.int32), dtype=wp.int32, device=device)
    sums = wp.empty(k, dtype=wp.float64, device=device)
    hits = wp.empty(k, dtype=wp.int32, device=device)
    if k:
        wp.launch(kernels.gather_seed_sums, dim=k, device=device, inputs=[picked, weight_sum, hit_count, sums, hits])
    hit_total = hits.numpy().astype(np.int64)
    factor = sums.numpy() / np.maximum(hit_total, 1)
    return Seeds(voxel_index, factor, factor[:, None] * light.rgb_intensity, hit_total)


def vertex_radiance_on_device(grid: VoxelGrid, paths: OpticalPaths, intensity: NDArray[np.floating],
                              vertices: NDArray[np.floating]) -> NDArray[np.float64]:
    """Per-vertex radiance ``(n, C)`` read from D on the device (:func:`sss_core.shading.radiance.vertex_radiance`'s rule).

    A vertex with no reached voxel within two voxels (a part no light reaches)
    needs the nearest reached voxel anywhere: those few are done on the host,
    which copies D once.
    """
    if not isinstance(paths, DeviceOpticalPaths):
        return vertex_radiance(grid, paths.depth_by_channel, intensity, vertices)
    wp, kernels = warp_module(), _kernels()
    device = paths.device_depth.device
    points = np.ascontiguousarray(vertices, dtype=np.float64)
    n_channels = paths.device_depth.shape[0]
    out = wp.zeros((len(points), n_channels), dtype=wp.float64, device=device)
    missing = wp.zeros(len(points), dtype=wp.int32, device=device)
    occupancy = getattr(grid, "device_occupancy", None)
    if occupancy is None:
        occupancy = wp.array(grid.occupancy.view(np.uint8), dtype=wp.uint8, device=device)
    if len(points):
        wp.launch(kernels.shade_vertices, dim=len(points), device=device,
                  inputs=[wp.array(points, dtype=wp.vec3d, device=device), paths.device_depth, occupancy,
                          wp.vec3d(*grid.origin), wp.float64(grid.voxel_size),
                          wp.array(np.asarray(intensity, dtype=np.float64), dtype=wp.float64, device=device),
                          out, missing])
    result = np.asarray(out.numpy(), dtype=np.float64)
    lost = missing.numpy() != 0
    if lost.any():
        result[lost] = vertex_radiance(grid, paths.depth_by_channel, intensity, points[lost])
    return result
