"""Pure functions from core results to PyVista datasets and display settings, for every view of the app.

No Qt and no plotter here: the interactive view (:mod:`app.render.scene`), the
comparison view and the notebook's views build their actors from these. One module per layer holds them
(:mod:`~app.render.surface_mesh`, :mod:`~app.render.slice_fields`,
:mod:`~app.render.front_geometry`, :mod:`~app.render.comparison_maps`); this
one holds the small ones (seeds, the path, the shadow map) and names them all.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render.comparison_maps import (
    DIFFERENCE_CMAP,
    comparison_gain,
    difference_values,
    symmetric_limit,
    volume_luminance,
)
from app.render.front_geometry import FRONT_SUBSAMPLE_VOXELS, beyond_front, front_image, front_surface
from app.render.slice_fields import (
    FIELD_STYLES,
    FieldStyle,
    field_plane,
    field_range,
    field_values,
    result_field_range,
    set_slice_values,
    slice_cells,
    slice_colour_range,
    slice_dataset,
    slice_index,
)
from app.render.surface_mesh import (
    MAX_DISPLAY_TRIANGLES,
    auto_exposure,
    luminance_range,
    mapped_surface_colours,
    surface_colours,
    surface_polydata,
)
from sss_core.result import SceneResult

__all__ = [
    "DIFFERENCE_CMAP", "comparison_gain", "difference_values", "symmetric_limit", "volume_luminance",
    "FRONT_SUBSAMPLE_VOXELS", "beyond_front", "front_image", "front_surface", "FIELD_STYLES", "FieldStyle",
    "field_plane", "field_range", "field_values", "result_field_range", "set_slice_values", "slice_cells", "slice_colour_range",
    "slice_dataset", "slice_index", "MAX_DISPLAY_TRIANGLES", "auto_exposure", "surface_colours",
    "luminance_range", "mapped_surface_colours", "surface_polydata", "seed_points", "path_polyline", "shadow_map_tiles",
]


def seed_points(result: SceneResult) -> pv.PolyData:
    """Seed voxel centres with their light fraction ``E_s / I`` as ``factor``.

    Examples
    --------
    >>> from app.render.layers import seed_points
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> points = seed_points(result)
    >>> points.n_points == len(result.seeds), bool(0 < points["factor"].min() <= points["factor"].max() <= 1)
    (True, True)
    """
    points = pv.PolyData(result.grid.centres(result.seeds.voxel_index))
    points.point_data["factor"] = result.seeds.factor
    return points


def path_polyline(points: NDArray[np.floating]) -> pv.PolyData:
    """A polyline through path points (a single vertex when the picked voxel is itself a seed).

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.layers import path_polyline
    >>> line = path_polyline(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]]))
    >>> line.n_points, line.n_lines  # one segment from voxel to voxel
    (3, 2)
    >>> path_polyline(np.array([[4.0, 5.0, 6.0]])).n_lines  # the picked voxel is a seed: its path is one point
    0
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 1:
        return pv.PolyData(points)
    return pv.lines_from_points(points)


def shadow_map_tiles(result: SceneResult) -> NDArray[np.uint8]:
    """The reflective shadow map's channels side by side as an RGB image ``(H, 4 W + 3 gaps, 3)``.

    Tiles, left to right: world x, y and z of the first hit (normalized to the
    mesh's bounding box, black where the map misses), and N·L (grey).
    Computed in float32 straight into the image (10 ms for a 512² map, three
    times less than in float64 with temporaries).

    Examples
    --------
    >>> from app.render.layers import shadow_map_tiles
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> tiles = shadow_map_tiles(run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32)))
    >>> tiles.shape, tiles.dtype.name  # four 32-pixel tiles and three 3-pixel gaps
    ((32, 137, 3), 'uint8')
    >>> bool((tiles[:, 32:35] == 40).all())  # the gaps are dark grey
    True
    """
    data = result.shadow_map.data
    lower, upper = result.mesh.bounds
    span = np.where(upper - lower > 0, upper - lower, 1.0)
    height, width = data.shape[:2]
    hit = np.isfinite(data[..., 0])
    image = np.full((height, 4 * width + 9, 3), 40, dtype=np.uint8)  # the gaps stay dark grey
    # Each position tile's colour at full scale, in 8-bit units.
    colours = np.array([[0.25, 0.45, 1.0], [0.2, 0.8, 0.3], [1.0, 0.4, 0.3]], dtype=np.float32) * np.float32(255.0)
    scale = (1.0 / span).astype(np.float32)
    offset = (-lower / span).astype(np.float32)
    half = np.float32(0.5)  # + 0.5 then truncation: rounding to the nearest level
    for c in range(3):
        value = data[..., c].astype(np.float32) * scale[c] + offset[c]
        np.clip(value, 0.0, 1.0, out=value)
        value[~hit] = 0.0
        column = c * (width + 3)
        image[:, column : column + width] = value[..., None] * colours[c] + half
    grey = np.clip(data[..., 3].astype(np.float32), 0.0, 1.0) * np.float32(255.0) + half
    image[:, 3 * (width + 3) :] = grey[..., None]
    return image
