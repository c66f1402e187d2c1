"""The surface as it is shown: a display copy of the mesh (decimated when large) and its colours."""

from __future__ import annotations

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from sss_core.geometry.mesh import Mesh
from sss_core.result import SceneResult
from sss_core.shading.radiance import tone_map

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
    >>> from sss_core.geometry.models import load_sphere
    >>> from app.render.surface_mesh import surface_polydata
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


def surface_colours(
    result: SceneResult, surface: pv.PolyData, *, exposure: float = 0.0, reflection: float = 0.0
) -> NDArray[np.uint8]:
    """8-bit sRGB per display vertex: the method's radiance plus ``reflection`` times the direct term, tone mapped."""
    index = np.asarray(surface.point_data["vertex_index"])
    linear = result.vertex_radiance[index]
    if reflection > 0.0:
        linear = linear + reflection * result.settings.light.direct_irradiance(
            result.mesh.vertices[index], np.asarray(surface.point_data["Normals"])
        )
    return tone_map(linear, exposure=exposure)


#: Rec. 709 weights: the luminance of linear RGB.
LUMINANCE_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])


def luminance_range(result: SceneResult) -> tuple[float, float]:
    """The span of the surface's luminance for a colour map: the brightest vertex down to 10⁻⁴ of it at most.

    Examples
    --------
    >>> from app.render.surface_mesh import luminance_range
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> low, high = luminance_range(run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32)))
    >>> 0 < low < high
    True
    """
    luminance = result.vertex_radiance @ LUMINANCE_WEIGHTS
    lit = luminance[luminance > 0]
    if len(lit) == 0:
        return (1e-4, 1.0)
    high = float(lit.max())
    return (max(float(lit.min()), high * 1e-4), high)


def mapped_surface_colours(
    result: SceneResult, surface: pv.PolyData, *, cmap: str, value_range: tuple[float, float] | None = None
) -> NDArray[np.uint8]:
    """8-bit sRGB per display vertex: the luminance of the method's radiance through ``cmap``, on a log scale over
    ``value_range`` (the data's own span, :func:`luminance_range`, when None). Dark vertices take the map's low end.
    """
    import matplotlib

    index = np.asarray(surface.point_data["vertex_index"])
    luminance = result.vertex_radiance[index] @ LUMINANCE_WEIGHTS
    low, high = value_range if value_range is not None else luminance_range(result)
    low = max(low, 1e-30)
    high = max(high, low * (1 + 1e-9))
    where = (np.log(np.clip(luminance, low, high)) - np.log(low)) / (np.log(high) - np.log(low))
    rgba = matplotlib.colormaps[cmap](where)
    return np.ascontiguousarray(np.round(rgba[:, :3] * 255.0), dtype=np.uint8)


def auto_exposure(result: SceneResult, *, percentile: float = 99.0) -> float:
    """The exposure (stops) that maps the given percentile of lit-vertex radiance to white.

    Examples
    --------
    >>> from app.render.surface_mesh import auto_exposure
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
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
