"""Slices through the voxel fields: which field and channel, its colours and range, and the cross-sections."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from sss_core.result import SceneResult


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
    >>> from app.render.slice_fields import field_plane, field_values
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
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
    >>> from app.render.slice_fields import field_range, field_values, result_field_range
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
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


def slice_colour_range(result: SceneResult, name: str, channel: int,
                       chosen: tuple[float, float] | None) -> tuple[float, float]:
    """The slices' colour range: ``chosen`` (the person's, View & slices → Range), else the field's whole span.

    A log-scaled field keeps its low end above zero; the field's span is reduced over the grid only when it is
    needed (no chosen range, or one that cannot be used).

    Examples
    --------
    >>> from app.render.slice_fields import slice_colour_range
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> slice_colour_range(result, "optical_depth", 0, (0.5, 1.5)), slice_colour_range(result, "radiance", 0, (0.0, 1.0))
    ((0.5, 1.5), (1e-06, 1.0))
    """
    if chosen is None:
        return result_field_range(result, name, channel)
    low, high = chosen
    if FIELD_STYLES[name].log_scale and low <= 0:
        if high <= 0:
            return result_field_range(result, name, channel)
        low = high * 1e-6
    return (low, high) if low < high else result_field_range(result, name, channel)
