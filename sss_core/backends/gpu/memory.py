"""Will a scene fit on the GPU? What the ``gpu`` backend allocates there, per voxel, pixel and triangle.

Per grid voxel, padding included, with C channels (3):

=================================== ============ ===========================
array                               bytes        lives
=================================== ============ ===========================
occupancy (voxelizer, uint8)        1            grid
crossing toggles (int32)            4            voxelizer, freed after
optical depth D (float64)           8 C          solve
predecessors (int32)                4 C          solve
seed accumulators (float64, int32)  12           seeds, freed after
seed compaction (int32)             4            seeds, freed after
occupancy, flat (medium's, uint8)   1            medium
κ field (float64), heterogeneous    8 C          medium
=================================== ============ ===========================

that is 58 bytes a voxel for a uniform material and 82 for a heterogeneous one
(the bricks' flags are 12 bytes per brick). The shadow map holds 32 bytes a
pixel (the depth buffer and face per pixel, positions, N·L and distance) and
the mesh about 120 bytes a triangle (vertices in voxel and screen units,
indices, face normals). A cube of 256³ voxels (258³ with the padding) needs
about 1.0 GB uniform, 1.4 GB heterogeneous; 512³ needs 7.9 GB and 11.1 GB
(:func:`device_memory_report`). The window keeps the result on screen while it
computes the next, so it holds D and the predecessors of two results, 36
bytes a voxel more than this estimate while a recompute runs.
"""

from __future__ import annotations

import math

from sss_core.backends.gpu.device import cuda_device, device_name
from sss_core.errors import SSSInputError

#: Bytes per voxel besides the channels' arrays: occupancy and the seeds' accumulators and compaction.
BYTES_PER_VOXEL = 22
#: Bytes per voxel and channel: D and the predecessors.
BYTES_PER_VOXEL_CHANNEL = 12
#: Extra bytes per voxel and channel of a heterogeneous material's κ field.
HETEROGENEOUS_BYTES_PER_VOXEL_CHANNEL = 8
#: Bytes per shadow-map pixel (float64 depth buffer, int32 face, float32 positions, N·L and distance).
BYTES_PER_SHADOW_MAP_PIXEL = 32
#: Bytes per mesh triangle on the device (float64 vertices in voxel and screen units, indices, normals).
BYTES_PER_TRIANGLE = 120
_GB = 1e9


def device_memory_bytes(grid_shape: tuple[int, int, int], channels: int = 3, *, heterogeneous: bool = False,
                        shadow_map_side: int = 0, triangles: int = 0) -> int:
    """Bytes the ``gpu`` backend allocates on the device for a scene (see the module doc).

    Examples
    --------
    >>> from sss_core.backends.gpu.memory import device_memory_bytes
    >>> round(device_memory_bytes((258, 258, 258)) / 1e9, 2)
    1.0
    >>> round(device_memory_bytes((514, 514, 514), heterogeneous=True) / 1e9, 1)
    11.1
    """
    per_voxel = BYTES_PER_VOXEL + int(channels) * (
        BYTES_PER_VOXEL_CHANNEL + (HETEROGENEOUS_BYTES_PER_VOXEL_CHANNEL if heterogeneous else 0))
    voxels = math.prod(int(n) for n in grid_shape)
    return (voxels * per_voxel + int(shadow_map_side) ** 2 * BYTES_PER_SHADOW_MAP_PIXEL
            + int(triangles) * BYTES_PER_TRIANGLE)


def device_memory_report() -> dict[str, dict[str, float]]:
    """GB the device needs for a cube of 256³ and 512³ voxels, uniform and heterogeneous, with a 3 px/voxel map.

    Examples
    --------
    >>> from sss_core.backends.gpu.memory import device_memory_report
    >>> report = device_memory_report()
    >>> sorted(report), sorted(report["256"])
    (['256', '512'], ['heterogeneous_gb', 'uniform_gb'])
    """
    out = {}
    for resolution in (256, 512):
        shape = (resolution + 2,) * 3
        side = min(3 * resolution * 2, 8192)  # the bounding sphere's diameter is up to twice the longest side
        out[str(resolution)] = {
            f"{kind}_gb": device_memory_bytes(shape, heterogeneous=kind == "heterogeneous", shadow_map_side=side,
                                              triangles=100_000) / _GB
            for kind in ("uniform", "heterogeneous")
        }
    return out


def check_device_memory(grid_shape: tuple[int, int, int], *, resolution: int | None = None, channels: int = 3,
                        heterogeneous: bool = False, shadow_map_side: int = 0, triangles: int = 0,
                        free_and_total: tuple[int, int] | None = None) -> None:
    """Refuse, in one sentence, a scene that will not fit in the GPU's free memory.

    ``free_and_total`` (bytes) replaces what the device reports; by default
    numba-cuda's ``get_memory_info`` of the current device.

    Examples
    --------
    >>> from sss_core.backends.gpu.memory import check_device_memory
    >>> check_device_memory((10, 10, 10), free_and_total=(10**9, 10**9))  # a thousand voxels always fit
    """
    needed = device_memory_bytes(grid_shape, channels, heterogeneous=heterogeneous, shadow_map_side=shadow_map_side,
                                 triangles=triangles)
    if free_and_total is None:
        info = cuda_device().current_context().get_memory_info()
        # The simulator reports no limit (infinity): nothing to refuse.
        free, total = (int(x) if math.isfinite(x) else 0 for x in info[:2])
    else:
        free, total = free_and_total
    if free <= 0 or needed <= free:
        return
    what = f"Resolution {resolution}" if resolution is not None else f"A grid of {'x'.join(map(str, grid_shape))}"
    raise SSSInputError(
        f"{what} needs about {needed / _GB:.1f} GB on the GPU ({device_name()}); {free / _GB:.1f} GB of its "
        f"{total / _GB:.1f} GB is free, so choose a lower resolution or --backend cpu."
    )
