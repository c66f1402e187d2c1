"""Writing results to files: fields (.vti), the shaded surface (.vtp), run statistics (.json).

The names of arrays and field data are part of the interface (DESIGN.md, Exports;
docs/exports.md, the docs' Exports page, gives each array's shape, units and what empty voxels hold):
point arrays ``occupancy``, ``kappa``, ``seed_irradiance``, ``optical_depth``,
``radiance``, ``predecessor``, ``seed_index`` on voxel centres, with origin and
spacing in mm; field data ``light_intensity``, ``neighbourhood``,
``coefficient_mode``, ``radiance_model``, ``voxel_size_mm``. The surface's point
arrays are ``radiance``, ``seed_irradiance`` and ``optical_depth``. With the
``soft`` model ``optical_depth`` is D_T and field data ``temperature`` gives T;
a picked voxel's ``path_density`` (3 components) is written when given.

Every array holds finite numbers or NaN, never inf, so the colour ranges of
ParaView and PyVista are finite: ``optical_depth`` is NaN where a voxel is
empty or no light reaches it. ``predecessor`` and ``seed_index`` are point ids
of the file itself (x fastest, as ``image.points[id]``), -1 where there is none.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sss_core.atomic import write_text, write_with
from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    import pyvista

    from sss_core.result import SceneResult


def _check_writable(path: str | os.PathLike[str], suffix: str) -> Path:
    target = Path(path)
    if target.suffix.lower() != suffix:
        raise SSSInputError(f"The file '{target}' should end in {suffix}.")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise SSSInputError(f"The folder '{folder}' does not exist; create it or choose another path for '{target.name}'.")
    return target


def fields_image(result: SceneResult, *, path_density: np.ndarray | None = None) -> pyvista.ImageData:
    """The voxel fields as a PyVista ImageData (points at voxel centres).

    Examples
    --------
    >>> from sss_core.outputs.io import fields_image
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> image = fields_image(run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32)))
    >>> image.dimensions, sorted(image.point_data.keys())[:2]
    ((10, 10, 10), ['kappa', 'occupancy'])
    """
    import pyvista as pv

    from sss_core.solver.path_seeds import path_seed_index

    grid = result.grid
    image = pv.ImageData(dimensions=grid.shape, spacing=(grid.voxel_size,) * 3, origin=tuple(grid.origin))

    def point_array(values: np.ndarray) -> np.ndarray:
        # ImageData point order is x fastest; our arrays are C order (z fastest).
        if values.ndim == 3:
            return np.ascontiguousarray(values.transpose(2, 1, 0).reshape(-1))
        return np.ascontiguousarray(values.transpose(2, 1, 0, 3).reshape(-1, values.shape[-1]))

    image.point_data["occupancy"] = point_array(grid.occupancy.astype(np.uint8))
    image.point_data["kappa"] = point_array(result.kappa)
    image.point_data["seed_irradiance"] = point_array(result.seed_irradiance)
    # The depth the model shades with: D_T for soft (the solver's D is its T = 0), D otherwise.
    image.point_data["optical_depth"] = point_array(_nan_where_unreached(result.optical_depth))
    image.point_data["radiance"] = point_array(result.radiance)
    image.point_data["predecessor"] = point_array(_point_ids(result.paths.predecessor, grid.shape))
    seeds = np.moveaxis(path_seed_index(result.paths), 0, -1)
    image.point_data["seed_index"] = point_array(_point_ids(seeds, grid.shape))
    image.field_data["light_intensity"] = np.asarray(result.settings.light.rgb_intensity)
    image.field_data["neighbourhood"] = np.array([result.settings.neighbourhood])
    image.field_data["coefficient_mode"] = np.array([result.settings.coefficient_mode])
    # Which model made ``radiance`` (paper: I·exp(−D); spreading: see sss_core.shading.spreading), so a file says it.
    image.field_data["radiance_model"] = np.array([result.settings.radiance_model])
    if result.settings.radiance_model == "soft":
        image.field_data["temperature"] = np.array([result.settings.temperature])
    if path_density is not None:
        # (C, nx, ny, nz) from SceneResult.path_density: 0 where no path to the picked voxel goes.
        image.point_data["path_density"] = point_array(np.moveaxis(np.asarray(path_density, dtype=np.float64), 0, -1))
    image.field_data["voxel_size_mm"] = np.array([grid.voxel_size])
    return image


def surface_mesh(result: SceneResult, *, radiance_only: bool = False) -> pyvista.PolyData:
    """The object's surface in mm with per-vertex ``radiance``, ``seed_irradiance`` and ``optical_depth``.

    Each has 3 components (red, green, blue). ``radiance`` is the surface's
    shading (:func:`sss_core.shading.radiance.vertex_radiance`); ``optical_depth`` is D
    interpolated the same way, over the reached occupied voxels around the
    vertex (the nearest reached voxel where none is around it); ``seed_irradiance``
    is E_s interpolated over the seed voxels around the vertex, 0 where none of
    the eight around it is a seed (the vertex is in shadow). ``radiance_only``
    leaves the last two out (an image needs only the shading).

    Examples
    --------
    >>> from sss_core.outputs.io import surface_mesh
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> surface = surface_mesh(result)
    >>> surface.point_data["radiance"].shape == (len(result.mesh.vertices), 3)
    True
    >>> sorted(surface.point_data.keys())
    ['optical_depth', 'radiance', 'seed_irradiance']
    """
    import pyvista as pv

    from sss_core.shading.radiance import sample_at_points

    grid, vertices = result.grid, result.mesh.vertices
    faces = np.hstack([np.full((len(result.mesh.faces), 1), 3), result.mesh.faces]).astype(np.int64)
    surface = pv.PolyData(vertices, faces.reshape(-1))
    surface.point_data["radiance"] = result.vertex_radiance
    if radiance_only:
        return surface
    seeds = np.zeros(grid.shape, dtype=bool)
    seeds.reshape(-1)[result.seeds.voxel_index] = True
    surface.point_data["seed_irradiance"] = sample_at_points(
        grid, result.seed_irradiance, vertices, valid=seeds, nearest=False
    )
    depth = result.paths.optical_depth
    reached = grid.occupancy & np.isfinite(depth[..., 0])
    surface.point_data["optical_depth"] = sample_at_points(grid, depth, vertices, valid=reached)
    return surface


def write_fields(result: SceneResult, path: str | os.PathLike[str], *, path_density: np.ndarray | None = None
                 ) -> Path:
    """Write the voxel fields to a ``.vti`` file (atomically: a failed write keeps any earlier file).

    ``path_density``, ``(C, nx, ny, nz)`` from :meth:`~sss_core.result.SceneResult.path_density`, adds that array.

    Examples
    --------
    >>> import pathlib, tempfile, pyvista
    >>> from sss_core.outputs.io import write_fields
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> path = write_fields(result, pathlib.Path(tempfile.mkdtemp()) / "box.vti")
    >>> "optical_depth" in pyvista.read(path).point_data
    True
    """
    target = _check_writable(path, ".vti")
    # The writer records each array's L2-norm range as an information key, and VTK's reader cannot parse a key
    # holding inf or NaN back. No array holds inf, and NaN never fills a whole array (every seed is reached), so
    # the keys are finite and the file is written as VTK writes it.
    write_with(target, fields_image(result, path_density=path_density).save)
    return target


def _nan_where_unreached(values: np.ndarray) -> np.ndarray:
    """A float copy with NaN in place of inf (empty and unreached voxels), so colour ranges stay finite."""
    out = np.array(values, dtype=np.float64, copy=True)
    out[~np.isfinite(out)] = np.nan
    return out


def _point_ids(linear: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """C-order linear voxel indices (any array, -1 for none) as the ImageData's point ids (x fastest), int32."""
    index = np.asarray(linear, dtype=np.int64)
    none = index < 0
    i, j, k = np.unravel_index(np.where(none, 0, index), shape)
    ids = i + shape[0] * (j + shape[1] * k)
    return np.where(none, -1, ids).astype(np.int32)


def write_surface(result: SceneResult, path: str | os.PathLike[str]) -> Path:
    """Write the shaded surface to a ``.vtp`` file (atomically: a failed write keeps any earlier file).

    Examples
    --------
    >>> import pathlib, tempfile, pyvista
    >>> from sss_core.outputs.io import write_surface
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> "radiance" in pyvista.read(write_surface(result, pathlib.Path(tempfile.mkdtemp()) / "box.vtp")).point_data
    True
    """
    target = _check_writable(path, ".vtp")
    surface = surface_mesh(result)
    write_with(target, surface.save)
    return target


def write_json(data: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write a JSON document (statistics, benchmark figures), atomically: a failed write keeps any earlier file.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from sss_core.outputs.io import write_json
    >>> path = write_json({"seeds": 3}, pathlib.Path(tempfile.mkdtemp()) / "stats.json")
    >>> json.loads(path.read_text())
    {'seeds': 3}
    """
    target = _check_writable(path, ".json")
    text = json.dumps(data, indent=2, default=_json_default) + "\n"  # a value JSON cannot hold fails before any write
    write_text(target, text)
    return target


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"cannot write {type(value).__name__} as JSON")
