"""Pure functions from core results to PyVista datasets and display settings.

No Qt and no plotter here: the interactive view (:mod:`app.render.scene`) and
the offscreen fallback renderer (:mod:`app.render.offscreen`) both build their
actors from these.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from sss_core.mesh import Mesh
from sss_core.pipeline import SceneResult
from sss_core.radiance import tone_map


@dataclass(frozen=True)
class FieldStyle:
    """How a slice field is coloured: colour map, log scale, and the title of its colour bar."""

    cmap: str
    log_scale: bool
    title: str


FIELD_STYLES: dict[str, FieldStyle] = {
    # Low optical depth means much light: a perceptually uniform map whose bright end is the lit side.
    "optical_depth": FieldStyle("viridis_r", False, "optical depth D"),
    # Radiance falls exponentially with depth, so only a log scale shows the interior.
    "radiance": FieldStyle("inferno", True, "radiance L"),
    "seed_irradiance": FieldStyle("hot", False, "seed irradiance E_s"),
    "kappa": FieldStyle("cividis", False, "kappa (1/mm)"),
}


#: Surfaces with more triangles are shown decimated: software OpenGL draws a 56k-triangle bunny 3x slower
#: than a 20k one, and the radiance, sampled from voxels, has no detail that the extra triangles would show.
MAX_DISPLAY_TRIANGLES = 20_000


def surface_polydata(mesh: Mesh, *, max_triangles: int | None = -1) -> pv.PolyData:
    """The mesh as PolyData for display, decimated to about ``max_triangles`` (None keeps every triangle).

    ``max_triangles`` defaults (-1) to :data:`MAX_DISPLAY_TRIANGLES`, read at call time.

    Decimation (``vtkDecimatePro``) only removes vertices, never moves them, so
    every display vertex is an original one: its index is in the point array
    ``vertex_index`` and its colour is the core's radiance at that vertex.
    ``Normals`` holds the original vertex normals.

    Examples
    --------
    >>> from sss_core.data import load_sphere
    >>> from app.render.layers import surface_polydata
    >>> poly = surface_polydata(load_sphere(subdivisions=4), max_triangles=1000)
    >>> poly.n_cells <= 1100, sorted(poly.point_data.keys())
    (True, ['Normals', 'vertex_index'])
    """
    if max_triangles == -1:
        max_triangles = MAX_DISPLAY_TRIANGLES
    faces = np.hstack([np.full((len(mesh.faces), 1), 3, dtype=np.int64), mesh.faces.astype(np.int64)]).ravel()
    poly = pv.PolyData(np.asarray(mesh.vertices, dtype=np.float64), faces)
    index = np.arange(len(mesh.vertices), dtype=np.int64)
    if max_triangles is not None and len(mesh.faces) > max_triangles:
        from scipy.spatial import cKDTree

        poly = poly.decimate_pro(1.0 - max_triangles / len(mesh.faces), preserve_topology=True)
        _, index = cKDTree(mesh.vertices).query(np.asarray(poly.points))
        index = np.asarray(index, dtype=np.int64)
        poly.point_data.clear()
    poly.point_data["vertex_index"] = index
    poly.point_data["Normals"] = mesh.vertex_normals()[index]
    return poly


def direct_irradiance(result: SceneResult, vertices: NDArray[np.floating], normals: NDArray[np.floating]) -> NDArray[np.float64]:
    """Unshadowed Lambertian irradiance I max(0, N·L) (÷ r² for a point light) per vertex, ``(n, 3)``."""
    light = result.settings.light
    vertices = np.asarray(vertices, dtype=np.float64)
    if light.kind == "directional":
        towards = np.broadcast_to(light.unit_direction, vertices.shape)
        falloff = np.ones(len(vertices))
    else:
        offset = np.asarray(light.position, dtype=np.float64) - vertices
        r2 = np.maximum(np.sum(offset**2, axis=1), 1e-12)
        towards = offset / np.sqrt(r2)[:, None]
        falloff = 1.0 / r2
    n_dot_l = np.maximum(np.einsum("ij,ij->i", normals, towards), 0.0)
    return (n_dot_l * falloff)[:, None] * light.rgb_intensity[None, :]


def surface_colours(
    result: SceneResult, surface: pv.PolyData, *, exposure: float = 0.0, reflection: float = 0.0
) -> NDArray[np.uint8]:
    """8-bit sRGB per display vertex: the method's radiance plus ``reflection`` times the direct term, tone mapped."""
    index = np.asarray(surface.point_data["vertex_index"])
    linear = result.vertex_radiance[index]
    if reflection > 0.0:
        linear = linear + reflection * direct_irradiance(
            result, result.mesh.vertices[index], np.asarray(surface.point_data["Normals"])
        )
    return tone_map(linear, exposure=exposure)


def auto_exposure(result: SceneResult, *, percentile: float = 99.0) -> float:
    """The exposure (stops) that maps the given percentile of lit-vertex radiance to white.

    Examples
    --------
    >>> from app.render.layers import auto_exposure
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> -2.0 < auto_exposure(result) < 2.0
    True
    """
    values = result.vertex_radiance.max(axis=1)
    values = values[values > 0]
    if len(values) == 0:
        return 0.0
    level = float(np.percentile(values, percentile))
    return float(np.clip(-np.log2(level), -20.0, 30.0)) if level > 0 else 0.0


def _channel_field(result: SceneResult, name: str, channel: int) -> NDArray[np.floating]:
    """One channel of a slice field as a ``(nx, ny, nz)`` view of the result (never to be written to)."""
    if name == "optical_depth":
        return result.paths.depth_by_channel[int(channel)]
    if name == "radiance":
        return np.moveaxis(result.radiance, -1, 0)[int(channel)]
    if name == "seed_irradiance":
        return np.moveaxis(result.seed_irradiance, -1, 0)[int(channel)]
    if name == "kappa":
        return np.moveaxis(result.kappa, -1, 0)[int(channel)]
    raise ValueError(f"Unknown slice field '{name}'; use one of {', '.join(FIELD_STYLES)}.")


def _shown(values: NDArray[np.floating], occupied: NDArray[np.bool_], name: str) -> NDArray[np.float64]:
    """A copy of field values in float64 with NaN where nothing is shown: outside, unreached, non-positive radiance."""
    out = np.array(values, dtype=np.float64, copy=True)
    hidden = ~occupied | ~np.isfinite(out)
    if name == "radiance":
        hidden |= out <= 0
    out[hidden] = np.nan
    return out


def field_values(result: SceneResult, name: str, channel: int) -> NDArray[np.float64]:
    """A scalar voxel field ``(nx, ny, nz)``: one channel of a slice field, NaN outside the object or where unreached.

    A copy: the result's arrays are never written to.
    """
    return _shown(_channel_field(result, name, channel), result.grid.occupancy, name)


def field_plane(result: SceneResult, name: str, channel: int, axis: int, index: int) -> NDArray[np.float64]:
    """One plane of :func:`field_values`, ``np.take(field_values(...), index, axis)``, without the whole field.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.layers import field_plane, field_values
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> whole = field_values(result, "optical_depth", 1)
    >>> np.array_equal(field_plane(result, "optical_depth", 1, 2, 6), whole[:, :, 6], equal_nan=True)
    True
    """
    values = np.take(_channel_field(result, name, channel), int(index), axis=int(axis))
    return _shown(values, np.take(result.grid.occupancy, int(index), axis=int(axis)), name)


def field_range(values: NDArray[np.float64], name: str) -> tuple[float, float]:
    """Colour range for a field: the finite span, from a small fraction of the peak for log-scaled fields."""
    finite = values[np.isfinite(values)]
    if len(finite) == 0:
        return (0.0, 1.0)
    return _range_from(float(finite.min()), float(finite.max()), name)


def _range_from(low: float, high: float, name: str) -> tuple[float, float]:
    if FIELD_STYLES[name].log_scale:
        high = max(high, 1e-30)
        low = max(low, high * 1e-4)
    elif name in ("optical_depth", "seed_irradiance"):
        low = 0.0
    if high <= low:
        high = low + max(abs(low) * 1e-3, 1e-9)
    return (low, high)


def result_field_range(result: SceneResult, name: str, channel: int) -> tuple[float, float]:
    """``field_range(field_values(result, name, channel), name)`` in reductions over the result's own array.

    No float64 copy of the grid and no gathered array of finite values: at
    resolution 128 this is a few milliseconds, where building the field was
    about thirty, at every new result while the slices show.

    Examples
    --------
    >>> from app.render.layers import field_range, field_values, result_field_range
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> all(result_field_range(result, name, 2) == field_range(field_values(result, name, 2), name)
    ...     for name in ("optical_depth", "radiance", "seed_irradiance", "kappa"))
    True
    """
    values = _channel_field(result, name, channel)
    shown = result.grid.occupancy & np.isfinite(values)
    if name == "radiance":
        shown &= values > 0
    if not shown.any():
        return (0.0, 1.0)
    low = float(np.min(values, where=shown, initial=np.inf))
    high = float(np.max(values, where=shown, initial=-np.inf))
    return _range_from(low, high, name)


def slice_dataset(result: SceneResult, values: NDArray[np.float64], axis: int, index: int) -> pv.UnstructuredGrid:
    """The object's cross-section on one axis-aligned plane of voxel centres, carrying ``values`` as ``field``.

    Only the quads whose four corners are occupied voxels are kept, so the
    slice has the object's outline and a click on it always lands inside the
    object (a full plane with transparent empty cells would catch the picks
    meant for what lies behind it).
    """
    cells = slice_cells(result, axis, index)
    set_slice_values(cells, np.take(values, index, axis=axis))
    return cells


def slice_cells(result: SceneResult, axis: int, index: int) -> pv.UnstructuredGrid:
    """The cross-section's geometry (see :func:`slice_dataset`) with a ``field`` array still to be filled.

    It depends only on the grid, the axis and the index, so a view keeps it
    while new results arrive and only refills ``field``
    (:func:`set_slice_values`). Point array ``vtkOriginalPointIds`` holds each
    point's index in the plane, in Fortran order.
    """
    grid = result.grid
    dims = list(grid.shape)
    dims[axis] = 1
    origin = np.array(grid.origin, dtype=np.float64)
    origin[axis] += index * grid.voxel_size
    image = pv.ImageData(dimensions=dims, spacing=(grid.voxel_size,) * 3, origin=origin)
    image.point_data["field"] = np.zeros(image.n_points)
    occupied = np.take(grid.occupancy, index, axis=axis)
    inside = occupied[:-1, :-1] & occupied[1:, :-1] & occupied[:-1, 1:] & occupied[1:, 1:]
    return image.extract_cells(np.flatnonzero(inside.ravel(order="F")))


def set_slice_values(cells: pv.UnstructuredGrid, plane: NDArray[np.float64]) -> None:
    """Fill a :func:`slice_cells` cross-section's ``field`` in place from the plane's values (2D)."""
    ids = np.asarray(cells.point_data["vtkOriginalPointIds"])
    field = cells.point_data["field"]
    field[:] = np.asarray(plane, dtype=np.float64).ravel(order="F")[ids]
    field.Modified()
    cells.Modified()


def slice_index(result: SceneResult, axis: int, fraction: float) -> int:
    """Voxel index along an axis for a fractional position in the grid."""
    n = result.grid.shape[axis]
    return int(np.clip(round(float(fraction) * (n - 1)), 0, n - 1))


# -- shortest-path front -------------------------------------------------------------------------------------------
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
    >>> from app.render.layers import front_image
    >>> from sss_core.pipeline import SceneSettings, run_scene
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
    >>> from app.render.layers import beyond_front
    >>> beyond_front(np.array([1.0, 2.0, 3.0]), np.array([0.5, 1.5, np.inf]), 1.0)
    array([ 1., nan, nan])
    """
    masked = np.array(values, dtype=np.float64, copy=True)
    masked[~(np.asarray(depth) <= t)] = np.nan
    return masked


def seed_points(result: SceneResult) -> pv.PolyData:
    """Seed voxel centres with their light fraction ``E_s / I`` as ``factor``."""
    points = pv.PolyData(result.grid.centres(result.seeds.voxel_index))
    points.point_data["factor"] = result.seeds.factor
    return points


def light_marker_position(result: SceneResult, distance_factor: float = 0.9) -> NDArray[np.float64]:
    """Where to draw the light: its position for a point light, or out along its direction for a directional one."""
    light = result.settings.light
    lower, upper = result.mesh.bounds
    centre = (lower + upper) / 2.0
    if light.kind == "point":
        return np.asarray(light.position, dtype=np.float64)
    return centre + light.unit_direction * float(np.linalg.norm(upper - lower)) * distance_factor


def path_polyline(points: NDArray[np.floating]) -> pv.PolyData:
    """A polyline through path points (a single vertex when the picked voxel is itself a seed)."""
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


# -- comparison ------------------------------------------------------------------------------------------------------
#: Diverging map for log2 ratios: blue where a method is darker than the reference, red where brighter.
DIFFERENCE_CMAP = "RdBu_r"


def difference_values(comparison: Any, name: str, *, raw: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """log2 of a method's luminance over the reference's per vertex and per voxel (None without volumes).

    After the method's best scale factors, as
    :func:`sss_core.compare.difference_maps` gives it, or of the raw values (``raw``).
    """
    from sss_core.compare import difference_maps

    return difference_maps(comparison, name, scaled=not raw)


def symmetric_limit(values: NDArray[np.floating], *, quantile: float = 0.9, step: float = 0.25,
                    largest: float = 4.0) -> float:
    """Colour limit ±L for a log ratio: the ``quantile`` of ``|values|`` rounded up to ``step``, at most ``largest``.

    The quantile and the cap keep the few vertices where one method is nearly
    black (ratios of many stops) from washing out the rest of the map.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.layers import symmetric_limit
    >>> symmetric_limit(np.array([-0.1, 0.3, 1.0, 1.0, np.nan])), symmetric_limit(np.zeros(3))
    (1.0, 0.25)
    >>> symmetric_limit(np.full(5, -12.0))
    4.0
    """
    finite = np.abs(np.asarray(values, dtype=np.float64))
    finite = finite[np.isfinite(finite)]
    if len(finite) == 0:
        return step
    level = float(np.quantile(finite, quantile))
    return float(min(largest, max(step, step * np.ceil(level / step - 1e-9))))


def comparison_gain(reference_radiance: NDArray[np.floating]) -> float:
    """The factor that maps the reference's 99th-percentile vertex luminance to 0.9 (as ``sss compare`` panels do)."""
    from sss_core.metrics import luminance

    lum = luminance(np.asarray(reference_radiance, dtype=np.float64))
    lum = lum[np.isfinite(lum) & (lum > 0)]
    level = float(np.quantile(lum, 0.99)) if len(lum) else 0.0
    return 0.9 / level if level > 0 else 1.0


def volume_luminance(volume: NDArray[np.floating], occupancy: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Luminance of a ``(nx, ny, nz, 3)`` volume field, NaN outside the object and where it is not positive."""
    from sss_core.metrics import luminance

    values = np.asarray(luminance(np.asarray(volume, dtype=np.float64)), dtype=np.float64)
    values[~occupancy | ~np.isfinite(values) | (values <= 0)] = np.nan
    return values
