"""Will a scene fit in memory? Refuse a grid that will not, before its arrays are allocated.

A grid of ``nx × ny × nz`` voxels costs a fixed number of bytes per voxel
and channel: the solver's optical depth and predecessors, its prepared
medium, the radiance and κ fields made for slices and exports, and the
material's per-voxel coefficients when it is heterogeneous. The figures
below were measured, not derived: a pipeline run (every stage, then
``SceneResult.radiance`` and ``SceneResult.kappa``) on the bunny at R = 64
and 128 and on the box at R = 128 (a grid almost full), the peak of
``tracemalloc`` and the growth of ``ru_maxrss`` per grid voxel after a
warm-up run. They gave 99–131 bytes per voxel for a uniform material (106 at
R = 128, the larger grid's figure being the steadier one) and 252–296 for a
layered one, all three channels; since the material is compiled (no numpy
temporaries), a layered or veined one takes 177–179 at R = 128. The constants
round those up a little, and ``tests/core/test_memory.py`` measures the peak
of a real scene against the estimate.

What is available is the least of the machine's ``MemAvailable``
(``/proc/meminfo``) and, for each of the process's own limits
(``RLIMIT_AS``, as ``ulimit -v`` sets; ``RLIMIT_DATA``), the limit minus
what the process already uses (``VmSize``, ``VmData`` in
``/proc/self/status``).
"""

from __future__ import annotations

import math
import resource

from sss_core.errors import SSSInputError

#: Bytes per grid voxel and colour channel of a uniform material's scene (measured: 106 per voxel for 3 channels).
BYTES_PER_VOXEL_CHANNEL = 40
#: The same for a heterogeneous material (layered, veined), whose coefficients are per-voxel arrays (measured:
#: 296 before the material was compiled; 177 and 179 per voxel for layered and veined at R = 128 since).
HETEROGENEOUS_BYTES_PER_VOXEL_CHANNEL = 66
#: Bytes per shadow-map pixel while the map is made (measured with tracemalloc at 1024² and 2048²: 36 at the peak).
BYTES_PER_SHADOW_MAP_PIXEL = 40
#: Extra bytes per voxel of the wider stencils (their crossed-voxel tables and the solver's larger working set),
#: measured with ``ru_maxrss`` on the bunny against the 26-neighbour run: 98 adds 37–41, 290 adds 168–186 at
#: R=64 and R=128.
STENCIL_BYTES_PER_VOXEL = {98: 45, 290: 190}
_GB = 1e9


def _kib_field(path: str, key: str) -> int | None:
    """A ``key: <n> kB`` line of a /proc file, in bytes; None where the file or line is missing."""
    try:
        with open(path) as stream:
            for line in stream:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def available_memory_bytes() -> int | None:
    """Bytes this process can still allocate: the least of free memory and its own limits; None when unknown.

    Examples
    --------
    >>> from sss_core.backends.memory import available_memory_bytes
    >>> available = available_memory_bytes()
    >>> available is None or available >= 0
    True
    """
    candidates = []
    free = _kib_field("/proc/meminfo", "MemAvailable")
    if free is not None:
        candidates.append(free)
    for limit, used_key in ((resource.RLIMIT_AS, "VmSize"), (resource.RLIMIT_DATA, "VmData")):
        soft, _ = resource.getrlimit(limit)
        if soft != resource.RLIM_INFINITY and soft >= 0:
            used = _kib_field("/proc/self/status", used_key) or 0
            candidates.append(max(0, soft - used))
    return min(candidates) if candidates else None


def scene_memory_bytes(grid_shape: tuple[int, int, int], channels: int = 3, *, heterogeneous: bool = False,
                       shadow_map_side: int = 0, neighbourhood: int = 26) -> int:
    """Bytes a scene on a grid of ``grid_shape`` needs: the grid and every field of its result.

    Parameters
    ----------
    grid_shape : tuple of int
        ``(nx, ny, nz)``, padding included.
    channels : int, default: 3
        Colour channels solved.
    heterogeneous : bool, default: False
        The material has per-voxel coefficients (``layered``, ``veined``).
    shadow_map_side : int, default: 0
        Pixels per side of the shadow map made for the grid.
    neighbourhood : int, default: 26
        The graph's stencil; 98 and 290 need more (:data:`STENCIL_BYTES_PER_VOXEL`).

    Examples
    --------
    >>> from sss_core.backends.memory import scene_memory_bytes
    >>> round(scene_memory_bytes((130, 101, 129)) / 1e6)
    203
    >>> round(scene_memory_bytes((130, 101, 129), neighbourhood=290) / 1e6)
    525
    """
    per_voxel = HETEROGENEOUS_BYTES_PER_VOXEL_CHANNEL if heterogeneous else BYTES_PER_VOXEL_CHANNEL
    voxels = math.prod(int(n) for n in grid_shape)
    return (voxels * (per_voxel * int(channels) + STENCIL_BYTES_PER_VOXEL.get(int(neighbourhood), 0))
            + int(shadow_map_side) ** 2 * BYTES_PER_SHADOW_MAP_PIXEL)


def check_memory(grid_shape: tuple[int, int, int], *, resolution: int | None = None, channels: int = 3,
                 heterogeneous: bool = False, shadow_map_side: int = 0, neighbourhood: int = 26) -> None:
    """Refuse, in one sentence, a grid whose scene will not fit in the memory this process can still use.

    Raises
    ------
    SSSInputError
        With the estimate and what is available, when the estimate is larger.

    Examples
    --------
    >>> from sss_core.backends.memory import check_memory
    >>> check_memory((10, 10, 10))  # a thousand voxels always fit
    """
    needed = scene_memory_bytes(grid_shape, channels, heterogeneous=heterogeneous, shadow_map_side=shadow_map_side,
                                neighbourhood=neighbourhood)
    available = available_memory_bytes()
    if available is None or needed <= available:
        return
    map_share = int(shadow_map_side) ** 2 * BYTES_PER_SHADOW_MAP_PIXEL / needed
    what = f"Resolution {resolution}" if resolution is not None else f"A grid of {'x'.join(map(str, grid_shape))}"
    raise SSSInputError(
        f"{what} needs about {needed / _GB:.1f} GB for the grid and its fields; {available / _GB:.1f} GB is "
        "available, so choose a lower resolution" + (" or a smaller shadow map." if map_share > 0.5 else ".")
    )
