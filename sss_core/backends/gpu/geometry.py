"""Voxelization, the reflective shadow map, seeds and vertex shading with numba-cuda.

- :func:`voxelize_on_device`: the ``scan`` voxelizer of :mod:`sss_core.geometry.voxelize`
  (exact parity by scan conversion, the same edge functions and tie rule), one
  thread per triangle, in float64: the same grid as the numba stage.
- :func:`shadow_map_on_device`: the depth-buffer raster of
  :func:`sss_core.lighting.light.render_shadow_map` (same framing, screen coordinates,
  keys, culling and tie rule), one thread per triangle, then one per pixel.
- :func:`seeds_on_device`: the rule of :func:`sss_core.lighting.seeds.seeds_from_shadow_map`
  with a dense per-voxel accumulator; from the same map, the same seed voxels
  and factors to rounding (the order of the atomic sums).
- :func:`vertex_radiance_on_device`: :func:`sss_core.shading.radiance.vertex_radiance`
  reading D on the device at the :class:`~sss_core.shading.radiance.VertexSampler`'s
  corner voxels.

A GPU may fuse a multiply and an add into one rounding where the CPU rounds
twice, so a centre or pixel within about 1e-15 of an edge or of the surface
may fall on the other side on a GPU; the simulator runs the kernels in
Python and gives the numba stages' results exactly.

The grid, the map and D stay on the device; :class:`DeviceVoxelGrid` and
:class:`DeviceShadowMap` hold both forms (the host copies the CPU stages and
the window read).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends.gpu.device import blocks_for, cuda_device, device_full, threads_per_block
from sss_core.backends.gpu.solver import DeviceOpticalPaths
from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import VoxelGrid, grid_for_mesh
from sss_core.lighting.light import Light, ShadowMap, ShadowMapFrame, shadow_map_frame
from sss_core.lighting.seeds import Seeds
from sss_core.shading.radiance import VertexSampler, vertex_radiance, vertex_sampler
from sss_core.solver.paths import OpticalPaths

#: The raster's "no face" (the atomic minimum's start).
NO_FACE = np.iinfo(np.int32).max


def _kernels() -> Any:
    from sss_core.backends.gpu import kernels

    return kernels


def _tile(threads: int) -> tuple[int, int]:
    """A 2-D block of about ``threads`` threads."""
    side = max(int(threads**0.5), 1)
    return side, max(threads // side, 1)


def _blocks_2d(shape: tuple[int, int], tile: tuple[int, int]) -> tuple[int, int]:
    return blocks_for(shape[0], tile[0]), blocks_for(shape[1], tile[1])


@dataclass(frozen=True, eq=False)
class DeviceVoxelGrid(VoxelGrid):
    """A :class:`~sss_core.geometry.voxelize.VoxelGrid` whose occupancy is also on the device (``(nx, ny, nz)`` uint8)."""

    device_occupancy: Any = None


def voxelize_on_device(mesh: Mesh, *, resolution: int = 128, voxel_size: float | None = None) -> DeviceVoxelGrid:
    """Solid voxelization on the device (see the module doc).

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.backends.gpu.geometry import voxelize_on_device
    >>> grid = voxelize_on_device(load_box(), resolution=8)  # a GPU, or numba-cuda's simulator
    >>> grid.shape, grid.n_occupied
    ((10, 10, 10), 512)
    """
    cuda, kernels = cuda_device(), _kernels()
    origin, h, shape = grid_for_mesh(mesh, resolution, voxel_size=voxel_size)
    # One transform per vertex, as the numba voxelizer does, so triangles sharing a vertex see the same coordinates.
    uvw = (np.asarray(mesh.vertices, dtype=np.float64) - np.asarray(origin, dtype=np.float64)) / float(h)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int32)
    toggles = device_full(shape, 0, np.int32)
    threads = threads_per_block(128)
    kernels.scan_faces[blocks_for(len(faces), threads), threads](cuda.to_device(np.ascontiguousarray(uvw)),
                                                                 cuda.to_device(faces), toggles)
    inside = cuda.device_array(shape, dtype=np.uint8)
    tile = _tile(threads_per_block())
    kernels.column_parity[_blocks_2d(shape[:2], tile), tile](toggles, inside)
    del toggles
    occupancy = inside.copy_to_host().view(np.bool_)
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
        return np.asarray(self.device_data.copy_to_host(), dtype=np.float32)

    @functools.cached_property
    def distance(self) -> NDArray[np.float32]:
        """``(H, W)`` distances on the host."""
        return np.asarray(self.device_distance.copy_to_host(), dtype=np.float32)


def shadow_map_on_device(mesh: Mesh, light: Light, *, resolution: int = 512,
                         cull_back_faces: bool = True) -> DeviceShadowMap:
    """The reflective shadow map rasterized on the device (see the module doc).

    ``cull_back_faces`` is :func:`~sss_core.lighting.light.render_shadow_map`'s (on by
    default here, as the pipeline's cpu stage uses it).

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.backends.gpu.geometry import shadow_map_on_device
    >>> from sss_core.lighting.light import Light
    >>> rsm = shadow_map_on_device(load_sphere(subdivisions=2), Light(direction=(0, 0, 1)), resolution=16)
    >>> rsm.data.shape, bool(rsm.n_dot_l.max() > 0.95)
    ((16, 16, 4), True)
    """
    if not 4 <= int(resolution) <= 8192:
        raise SSSInputError(f"The shadow-map resolution must be 4 to 8192 pixels; got {resolution}.")
    cuda, kernels = cuda_device(), _kernels()
    frame = shadow_map_frame(mesh, light, int(resolution))
    n, eye, u, v, w, scale = frame.resolution, frame.eye, frame.u, frame.v, frame.w, frame.scale
    # The screen coordinates and keys of render_shadow_map, on the host: one small pass over the vertices.
    relative = mesh.vertices - (eye if light.kind == "point" else frame.centre)
    along_u, along_v, along_w = relative @ u, relative @ v, relative @ w
    if light.kind == "directional":
        px, py = along_u / scale, along_v / scale
        key = 1.5 * frame.radius + along_w
    else:
        px, py = along_u / (along_w * scale), along_v / (along_w * scale)
        key = -1.0 / along_w
    screen = np.empty((len(mesh.vertices), 2))
    screen[:, 0] = (px + 1.0) * (n / 2.0) - 0.5
    screen[:, 1] = (n - 1) - ((py + 1.0) * (n / 2.0) - 0.5)
    faces = mesh.faces
    normals = mesh.face_normals()
    if not cull_back_faces:
        drawn = np.ones(len(faces), dtype=np.uint8)
    elif light.kind == "directional":
        drawn = (normals @ w < 0.0).astype(np.uint8)
    else:
        drawn = (np.einsum("ij,ij->i", relative[faces[:, 0]], normals) < 0.0).astype(np.uint8)
    nearest = device_full((n, n), np.inf, np.float64)
    face_of = device_full((n, n), NO_FACE, np.int32)
    device_screen, device_key = cuda.to_device(screen), cuda.to_device(np.ascontiguousarray(key, dtype=np.float64))
    device_faces, device_drawn = cuda.to_device(np.ascontiguousarray(faces, dtype=np.int32)), cuda.to_device(drawn)
    threads = threads_per_block(128)
    blocks = blocks_for(len(faces), threads)
    for stage in (0, 1):
        kernels.raster_faces[blocks, threads](device_screen, device_key, device_faces, device_drawn, stage, nearest,
                                              face_of)
    data = cuda.device_array((n, n, 4), dtype=np.float32)
    distance = cuda.device_array((n, n), dtype=np.float32)
    tile = _tile(threads_per_block())
    kernels.shade_shadow_map[_blocks_2d((n, n), tile), tile](
        face_of, nearest, cuda.to_device(np.ascontiguousarray(normals)), int(light.kind == "point"),
        cuda.to_device(np.asarray(eye, dtype=np.float64)), cuda.to_device(np.asarray(u, dtype=np.float64)),
        cuda.to_device(np.asarray(v, dtype=np.float64)), cuda.to_device(np.asarray(w, dtype=np.float64)),
        float(scale), NO_FACE, data, distance)
    return DeviceShadowMap(data, distance, frame)


def seeds_on_device(grid: VoxelGrid, shadow_map: ShadowMap, light: Light) -> Seeds:
    """Seed voxels and their irradiance from a shadow map, binned on the device (see the module doc).

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.backends.gpu.geometry import seeds_on_device, shadow_map_on_device, voxelize_on_device
    >>> from sss_core.lighting.light import Light
    >>> light, sphere = Light(direction=(0, 0, 1)), load_sphere(subdivisions=2)
    >>> grid = voxelize_on_device(sphere, resolution=8)
    >>> seeds = seeds_on_device(grid, shadow_map_on_device(sphere, light, resolution=16), light)
    >>> bool(len(seeds) > 0 and (seeds.factor <= 1).all())
    True
    """
    cuda, kernels = cuda_device(), _kernels()
    shadow_map.frame.check_light(light)
    size = grid.occupancy.size
    data = getattr(shadow_map, "device_data", None)
    if data is None:
        data = cuda.to_device(np.ascontiguousarray(shadow_map.data, dtype=np.float32))
    occupancy = getattr(grid, "device_occupancy", None)
    if occupancy is None:
        occupancy = cuda.to_device(np.ascontiguousarray(grid.occupancy).view(np.uint8))
    weight_sum = device_full(size, 0.0, np.float64)
    hit_count = device_full(size, 0, np.int32)
    tile = _tile(threads_per_block())
    kernels.bin_seed_hits[_blocks_2d(data.shape[:2], tile), tile](
        data, int(light.kind == "point"), cuda.to_device(np.asarray(shadow_map.frame.eye, dtype=np.float64)),
        occupancy, cuda.to_device(np.asarray(grid.origin, dtype=np.float64)), float(grid.voxel_size), weight_sum,
        hit_count)
    # At most one seed per lit pixel: the list needs no more room than the map has pixels.
    room = min(size, int(data.shape[0]) * int(data.shape[1]))
    found = cuda.device_array(max(room, 1), dtype=np.int32)
    count = device_full(1, 0, np.int32)
    threads = threads_per_block()
    kernels.gather_hit_voxels[blocks_for(size, threads), threads](hit_count, found, count)
    k = int(count.copy_to_host()[0])
    # The seeds in voxel order, as the cpu stage gives them; only their sums come back, not the accumulators.
    voxel_index = np.sort(found[:k].copy_to_host()).astype(np.int64) if k else np.zeros(0, dtype=np.int64)
    sums, hits = np.zeros(k), np.zeros(k, dtype=np.int32)
    if k:
        device_sums, device_hits = cuda.device_array(k, dtype=np.float64), cuda.device_array(k, dtype=np.int32)
        kernels.gather_seed_sums[blocks_for(k, threads), threads](cuda.to_device(voxel_index.astype(np.int32)),
                                                                  weight_sum, hit_count, device_sums, device_hits)
        sums, hits = device_sums.copy_to_host(), device_hits.copy_to_host()
    hit_total = hits.astype(np.int64)
    factor = sums / np.maximum(hit_total, 1)
    return Seeds(voxel_index, factor, factor[:, None] * light.rgb_intensity, hit_total)


@dataclass(frozen=True, eq=False)
class DeviceSampler:
    """A :class:`~sss_core.shading.radiance.VertexSampler`'s corner voxels, corners and weights on the device."""

    voxels: Any
    corner: Any
    weight: Any


#: The device copy of each sampler in use, dropped with it.
_DEVICE_SAMPLERS: dict[int, tuple[VertexSampler, DeviceSampler]] = {}


def _device_sampler(sampler: VertexSampler) -> DeviceSampler:
    """The sampler on the device, uploaded once per sampler (the pipeline keeps one per grid)."""
    held = _DEVICE_SAMPLERS.get(id(sampler))
    if held is not None and held[0] is sampler:
        return held[1]
    cuda = cuda_device()
    made = DeviceSampler(cuda.to_device(np.ascontiguousarray(sampler.voxels, dtype=np.int64)),
                         cuda.to_device(np.ascontiguousarray(sampler.corner, dtype=np.int32)),
                         cuda.to_device(np.ascontiguousarray(sampler.weight, dtype=np.float64)))
    _DEVICE_SAMPLERS.clear()  # one grid's sampler at a time
    _DEVICE_SAMPLERS[id(sampler)] = (sampler, made)
    return made


def vertex_radiance_on_device(grid: VoxelGrid, paths: OpticalPaths, intensity: NDArray[np.floating],
                              vertices: NDArray[np.floating], *,
                              sampler: VertexSampler | None = None) -> NDArray[np.float64]:
    """Per-vertex radiance ``(n, C)`` read from D on the device (:func:`sss_core.shading.radiance.vertex_radiance`'s rule).

    A vertex with no reached corner (a part no light reaches nearby) needs
    the nearest reached voxel: those few are done on the host, which copies D
    once.
    """
    if sampler is None:
        sampler = vertex_sampler(grid, vertices)
    if not isinstance(paths, DeviceOpticalPaths):
        return vertex_radiance(grid, paths.depth_by_channel, intensity, vertices, sampler=sampler)
    cuda, kernels = cuda_device(), _kernels()
    rgb = np.asarray(intensity, dtype=np.float64)
    n_channels = int(paths.device_depth.shape[0])
    points = sampler.points
    out = np.zeros((len(points), n_channels))
    if len(points) == 0:
        return out
    on_device = _device_sampler(sampler)
    n_corners = len(sampler.voxels)
    radiance = cuda.device_array((n_channels, max(n_corners, 1)), dtype=np.float64)
    reached = cuda.device_array(max(n_corners, 1), dtype=np.uint8)
    threads = threads_per_block()
    if n_corners:
        kernels.gather_corner_radiance[blocks_for(n_corners, threads), threads](
            paths.device_depth, on_device.voxels, cuda.to_device(rgb), radiance, reached)
    device_out = cuda.device_array((len(points), n_channels), dtype=np.float64)
    missing = cuda.device_array(len(points), dtype=np.uint8)
    kernels.weighted_corners[blocks_for(len(points), threads), threads](radiance, reached, on_device.corner,
                                                                       on_device.weight, device_out, missing)
    out = device_out.copy_to_host()
    lost = missing.copy_to_host() != 0
    if lost.any():
        out[lost] = vertex_radiance(grid, paths.depth_by_channel, rgb, points[lost])
    return out
