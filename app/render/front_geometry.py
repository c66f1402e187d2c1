"""The shortest-path front's geometry: the isosurface D = t, and the voxels it has not reached."""

from __future__ import annotations

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from sss_core.result import SceneResult

#: While Play runs on a grid with more voxels than this, the front's isosurface is contoured on every second
#: voxel (eight times fewer voxels and four times fewer triangles to draw); it is contoured in full when Play stops.
FRONT_SUBSAMPLE_VOXELS = 1_000_000


def front_image(result: SceneResult, channel: int, *, subsample: int = 1) -> pv.ImageData:
    """D of one channel on the voxel centres as ImageData (point array ``D``), for contouring the front.

    Empty and unreached voxels get a value above the largest finite D, so every
    isosurface ``D = t`` closes along the object's boundary instead of running
    out of the grid. ``subsample`` keeps every n-th voxel along each axis.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.front_geometry import front_image
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> image = front_image(result, 0)
    >>> depth = result.paths.depth_by_channel[0]
    >>> image.dimensions == result.grid.shape, bool(np.asarray(image["D"]).max() > depth[np.isfinite(depth)].max())
    (True, True)
    """
    grid = result.grid
    depth = result.paths.depth_by_channel[int(channel)]
    reached = grid.occupancy & np.isfinite(depth)
    largest = float(depth[reached].max()) if reached.any() else 0.0
    fill = 2.0 * largest + 1.0
    values = np.where(reached, depth, fill)
    origin = np.asarray(grid.origin, dtype=np.float64)
    step = max(int(subsample), 1)
    if step > 1:
        # The kept voxels may include the object's last layer: a margin of "beyond" keeps the surface closed.
        values = np.pad(values[::step, ::step, ::step], 1, constant_values=fill)
        origin = origin - step * grid.voxel_size
    image = pv.ImageData(dimensions=values.shape, spacing=(grid.voxel_size * step,) * 3, origin=origin)
    image.point_data["D"] = values.ravel(order="F")
    return image


def front_surface(image: pv.ImageData, depth: float) -> pv.PolyData:
    """The isosurface ``D = depth`` of a :func:`front_image` (flying edges: about 5 ms at resolution 64)."""
    return image.contour([float(depth)], scalars="D", method="flying_edges", compute_normals=True,
                         compute_scalars=False)


def beyond_front(values: NDArray[np.float64], depth: NDArray[np.floating], t: float) -> NDArray[np.float64]:
    """A copy of a voxel field with NaN where the front at ``t`` has not arrived (``D > t`` or unreached).

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.front_geometry import beyond_front
    >>> beyond_front(np.array([1.0, 2.0, 3.0]), np.array([0.5, 1.5, np.inf]), 1.0)
    array([ 1., nan, nan])
    """
    masked = np.array(values, dtype=np.float64, copy=True)
    masked[~(np.asarray(depth) <= t)] = np.nan
    return masked
