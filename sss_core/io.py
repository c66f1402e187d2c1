"""Writing results to files: fields (.vti), the shaded surface (.vtp), run statistics (.json).

The names of arrays and field data are part of the interface (DESIGN.md, Exports):
point arrays ``occupancy``, ``kappa``, ``seed_irradiance``, ``optical_depth``,
``radiance`` on voxel centres, with origin and spacing in mm; field data
``light_intensity``, ``neighbourhood``, ``coefficient_mode``, ``radiance_model``, ``voxel_size_mm``.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sss_core.atomic import atomic_path, write_text, write_with
from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    import pyvista

    from sss_core.pipeline import SceneResult


def _check_writable(path: str | os.PathLike[str], suffix: str) -> Path:
    target = Path(path)
    if target.suffix.lower() != suffix:
        raise SSSInputError(f"The file '{target}' should end in {suffix}.")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise SSSInputError(f"The folder '{folder}' does not exist; create it or choose another path for '{target.name}'.")
    return target


def fields_image(result: SceneResult) -> pyvista.ImageData:
    """The voxel fields as a PyVista ImageData (points at voxel centres).

    Examples
    --------
    >>> from sss_core.io import fields_image
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> image = fields_image(run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32)))
    >>> image.dimensions, sorted(image.point_data.keys())[:2]
    ((10, 10, 10), ['kappa', 'occupancy'])
    """
    import pyvista as pv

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
    image.point_data["optical_depth"] = point_array(result.paths.optical_depth)
    image.point_data["radiance"] = point_array(result.radiance)
    image.field_data["light_intensity"] = np.asarray(result.settings.light.rgb_intensity)
    image.field_data["neighbourhood"] = np.array([result.settings.neighbourhood])
    image.field_data["coefficient_mode"] = np.array([result.settings.coefficient_mode])
    # Which model made ``radiance`` (paper: I·exp(−D); spreading: see sss_core.spreading), so a file says it.
    image.field_data["radiance_model"] = np.array([result.settings.radiance_model])
    image.field_data["voxel_size_mm"] = np.array([grid.voxel_size])
    return image


def surface_mesh(result: SceneResult) -> pyvista.PolyData:
    """The object's surface in mm with per-vertex ``radiance`` (3 components).

    Examples
    --------
    >>> from sss_core.io import surface_mesh
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> surface_mesh(result).point_data["radiance"].shape == (len(result.mesh.vertices), 3)
    True
    """
    import pyvista as pv

    faces = np.hstack([np.full((len(result.mesh.faces), 1), 3), result.mesh.faces]).astype(np.int64)
    surface = pv.PolyData(result.mesh.vertices, faces.reshape(-1))
    surface.point_data["radiance"] = result.vertex_radiance
    return surface


def write_fields(result: SceneResult, path: str | os.PathLike[str]) -> Path:
    """Write the voxel fields to a ``.vti`` file (atomically: a failed write keeps any earlier file).

    Examples
    --------
    >>> import pathlib, tempfile, pyvista
    >>> from sss_core.io import write_fields
    >>> from sss_core.pipeline import run_scene, SceneSettings
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> path = write_fields(result, pathlib.Path(tempfile.mkdtemp()) / "box.vti")
    >>> "optical_depth" in pyvista.read(path).point_data
    True
    """
    target = _check_writable(path, ".vti")
    with atomic_path(target, allow_empty=False) as temporary:
        fields_image(result).save(temporary)
        # The writer records each array's L2-norm range as an information key; for optical_depth, whose
        # unreachable voxels are inf, VTK's reader cannot parse that key back and warns. The key is only
        # a cache, so drop the ones holding inf (the arrays are base64 text and never contain the tag).
        text = temporary.read_text(encoding="latin-1")
        cleaned = re.sub(r"\s*<InformationKey name=\"L2_NORM_RANGE\"[^>]*>(?:(?!</InformationKey>).)*?inf"
                         r"(?:(?!</InformationKey>).)*</InformationKey>", "", text, flags=re.S)
        if cleaned != text:
            temporary.write_text(cleaned, encoding="latin-1")
    return target


def write_surface(result: SceneResult, path: str | os.PathLike[str]) -> Path:
    """Write the shaded surface to a ``.vtp`` file (atomically: a failed write keeps any earlier file).

    Examples
    --------
    >>> import pathlib, tempfile, pyvista
    >>> from sss_core.io import write_surface
    >>> from sss_core.pipeline import SceneSettings, run_scene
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
    >>> from sss_core.io import write_json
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
