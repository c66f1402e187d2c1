"""A line probe: the voxel fields sampled along a segment through the object, and its table.

Samples are evenly spaced from ``start`` to ``end`` (both in mm, both
included). ``linear`` interpolation is :func:`sss_core.shading.radiance.sample_at_points`
(trilinear over the voxels where the field has a value, renormalised), the
same rule the surface shading uses; ``nearest`` takes the value of the voxel
that holds the sample. A sample whose voxel is empty, or where the field has
no value (D is infinite where no light arrives), is NaN.

Fields are named arrays ``(nx, ny, nz, C)`` on the scene's grid;
:func:`scene_fields` gives the shortest-path method's ``optical_depth``,
``radiance`` and ``kappa`` and, for a comparison, each method's volume
radiance as ``radiance:NAME`` (after its best scale factor onto the reference,
so that the curves share one scale).

Examples
--------
>>> import numpy as np
>>> from sss_core.analysis.probe import probe_line
>>> from sss_core.geometry.voxelize import VoxelGrid
>>> occupancy = np.zeros((6, 3, 3), bool)
>>> occupancy[1:5, 1, 1] = True
>>> grid = VoxelGrid(occupancy, np.zeros(3), 1.0)
>>> x = np.arange(6.0)[:, None, None, None] * np.ones((6, 3, 3, 1))
>>> probe = probe_line(grid, {"x": x}, (1, 1, 1), (4, 1, 1), samples=4)
>>> probe.distance_mm.tolist(), probe.values["x"][:, 0].tolist()
([0.0, 1.0, 2.0, 3.0], [1.0, 2.0, 3.0, 4.0])
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.shading.radiance import radiance_field, sample_at_points

if TYPE_CHECKING:
    from sss_core.result import SceneResult

Interpolation = Literal["linear", "nearest"]
#: A field on the grid, or a function that makes it on a region (a tuple of three slices) of the grid.
FieldSource = NDArray[np.floating] | Callable[[tuple[slice, slice, slice]], NDArray[np.floating]]
#: How many samples a probe may take.
SAMPLES_RANGE = (2, 100_000)
#: The default number of samples: about two per voxel across a resolution-128 grid.
DEFAULT_SAMPLES = 256
CHANNELS = ("red", "green", "blue")


@dataclass(frozen=True, eq=False)
class LineProbe:
    """Fields sampled along a segment.

    Parameters
    ----------
    start, end : numpy.ndarray
        ``(3,)`` the segment's ends in mm.
    points : numpy.ndarray
        ``(n, 3)`` the samples in mm.
    distance_mm : numpy.ndarray
        ``(n,)`` each sample's distance from ``start``.
    inside : numpy.ndarray
        ``(n,)`` True where the sample's voxel is occupied.
    values : dict
        Field name to ``(n, C)`` values (NaN where the field has none).
    """

    start: NDArray[np.float64]
    end: NDArray[np.float64]
    points: NDArray[np.float64]
    distance_mm: NDArray[np.float64]
    inside: NDArray[np.bool_]
    values: dict[str, NDArray[np.float64]]

    def columns(self) -> tuple[str, ...]:
        """The table's columns: distance, x, y, z, inside, then ``FIELD_CHANNEL`` for each field and channel."""
        names = [f"{name}_{CHANNELS[c] if c < 3 else c}" for name, v in self.values.items() for c in range(v.shape[1])]
        return ("distance_mm", "x_mm", "y_mm", "z_mm", "inside", *names)

    def rows(self) -> list[dict[str, Any]]:
        """One row per sample, keyed by :meth:`columns` (NaN stays NaN; the CSV writer leaves it empty).

        Examples
        --------
        >>> import numpy as np
        >>> from sss_core.analysis.probe import probe_line
        >>> from sss_core.geometry.voxelize import VoxelGrid
        >>> grid = VoxelGrid(np.pad(np.ones((2, 1, 1), bool), 1), np.zeros(3), 1.0)
        >>> probe = probe_line(grid, {"k": np.ones((*grid.shape, 3))}, (1, 1, 1), (2, 1, 1), samples=2)
        >>> probe.rows()[1]["k_green"], probe.rows()[1]["distance_mm"]
        (1.0, 1.0)
        """
        columns = self.columns()
        table = np.column_stack([self.distance_mm, self.points, self.inside.astype(np.float64),
                                 *[v for v in self.values.values()]])
        return [{name: (bool(row[4]) if name == "inside" else float(value)) for name, value in zip(columns, row, strict=True)}
                for row in table]


def _point(value: Any, what: str) -> NDArray[np.float64]:
    point = np.asarray(value, dtype=np.float64).reshape(-1)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise SSSInputError(f"The probe's {what} must be three finite coordinates in mm; got {value!r}.")
    return point


def probe_line(grid: VoxelGrid, fields: Mapping[str, FieldSource], start: Any, end: Any, *,
               samples: int = DEFAULT_SAMPLES, interpolation: Interpolation = "linear") -> LineProbe:
    """Sample named fields ``(nx, ny, nz, C)`` along the segment from ``start`` to ``end`` (mm).

    A field may also be a function of a region (three slices of the grid) that returns the field there, so that
    a derived field (the radiance from D) is made only around the line.

    Raises :class:`~sss_core.errors.SSSInputError` (one sentence) for a segment of zero length, one that never
    passes through an occupied voxel, a sample count out of range or a field that does not fit the grid.
    """
    a, b = _point(start, "start"), _point(end, "end")
    length = float(np.linalg.norm(b - a))
    if length < 1e-9 * max(grid.voxel_size, 1e-300):
        raise SSSInputError(f"The probe line starts and ends at the same point ({', '.join(f'{c:g}' for c in a)}) "
                            "mm; drag a line, or pick two different points.")
    low, high = SAMPLES_RANGE
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not low <= samples <= high:
        raise SSSInputError(f"A probe takes {low} to {high} samples; got {samples!r}.")
    if interpolation not in ("linear", "nearest"):
        raise SSSInputError(f"The probe's interpolation is 'linear' or 'nearest'; got {interpolation!r}.")
    t = np.linspace(0.0, 1.0, int(samples))
    points = a + t[:, None] * (b - a)
    voxel_float = (points - grid.origin) / grid.voxel_size
    within = np.all((voxel_float > -0.5) & (voxel_float < np.asarray(grid.shape) - 0.5), axis=1)
    ijk = grid.voxel_of(points)
    inside = within & grid.occupancy[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    if not inside.any():
        lower = grid.origin - grid.voxel_size / 2
        upper = grid.origin + (np.asarray(grid.shape) - 0.5) * grid.voxel_size
        raise SSSInputError(
            f"The probe line from ({', '.join(f'{c:.3g}' for c in a)}) to ({', '.join(f'{c:.3g}' for c in b)}) mm "
            f"does not pass through the object (its grid spans ({', '.join(f'{c:.3g}' for c in lower)}) to "
            f"({', '.join(f'{c:.3g}' for c in upper)}) mm); draw it across the object.")
    # Only the block of voxels around the line is read: a probe costs the same on any grid.
    lo = np.maximum(ijk.min(axis=0) - 1, 0)
    hi = np.maximum(np.minimum(ijk.max(axis=0) + 2, grid.shape), np.minimum(lo + 2, grid.shape))
    lo = np.minimum(lo, hi - 2)
    region = (slice(lo[0], hi[0]), slice(lo[1], hi[1]), slice(lo[2], hi[2]))
    block = VoxelGrid(grid.occupancy[region], grid.origin + lo * grid.voxel_size, grid.voxel_size)
    local = ijk - lo
    values = {}
    for name, source in fields.items():
        array = np.asarray(source(region) if callable(source) else source[region], dtype=np.float64)
        if array.ndim != 4 or array.shape[:3] != block.shape:
            shape = array.shape if callable(source) else np.shape(source)
            raise SSSInputError(f"The field '{name}' has shape {shape}; a probe needs (nx, ny, nz, C) on the grid "
                                f"{grid.shape}.")
        valid = block.occupancy & np.all(np.isfinite(array), axis=-1)
        if interpolation == "linear" and valid.any():
            sampled = sample_at_points(block, np.where(valid[..., None], array, 0.0), points, valid=valid)
        else:
            sampled = array[local[:, 0], local[:, 1], local[:, 2]].copy()
        has_value = inside & valid[local[:, 0], local[:, 1], local[:, 2]]
        sampled[~has_value] = np.nan
        values[name] = sampled
    return LineProbe(a, b, points, t * length, inside, values)


def scene_fields(result: SceneResult, comparison: Any = None) -> dict[str, FieldSource]:
    """The fields a probe shows: D, radiance and κ of ``result``, and the compared methods' volume radiance.

    ``comparison`` is a :class:`sss_core.compare.Comparison` of this result's grid, or None. Each method with
    a volume solution gives ``radiance:NAME`` times its best scale factor (the reference as it is). The
    radiance is made only where a probe reads it.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.analysis.probe import scene_fields
    >>> fields = scene_fields(run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32)))
    >>> list(fields), fields["kappa"].shape, fields["radiance"]((slice(2, 4),) * 3).shape
    (['optical_depth', 'radiance', 'kappa'], (10, 10, 10, 3), (2, 2, 2, 3))
    """
    depth = result.paths.optical_depth  # inf where no light arrives: the probe leaves those samples NaN
    intensity = result.settings.light.rgb_intensity
    fields: dict[str, FieldSource] = {
        "optical_depth": depth,
        # The path method's own radiance, I·exp(−D), whatever radiance model shades the surface.
        "radiance": lambda region: radiance_field(depth[region], intensity),
        "kappa": result.kappa,
    }
    if comparison is not None:
        for name, method in comparison.results.items():
            volume = method.estimate.volume_radiance
            if volume is None or np.shape(volume)[:3] != result.grid.shape:
                continue
            scale = 1.0 if method.metrics is None else float(method.metrics.get("scale", 1.0))
            fields[f"radiance:{name}"] = _scaled(np.asarray(volume, dtype=np.float64), scale)
    return fields


def _scaled(volume: NDArray[np.float64], scale: float) -> Callable[[tuple[slice, slice, slice]], NDArray[np.float64]]:
    """A field source: ``scale`` times ``volume`` on the region asked for."""
    return lambda region: scale * volume[region]
