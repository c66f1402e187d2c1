"""SSS Explorer's core: translucency by shortest optical paths on a voxel graph.

GUI-free: mesh, voxelize, material, light, graph, paths, radiance, pipeline,
io, render, compare, plugins and the ``sss`` command. See ``DESIGN.md``.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING


def numba_environment() -> dict[str, str]:
    """The environment numba needs, for this process and any child process: its threading layer.

    numba's default threading layer probes TBB first and warns when the TBB
    that other wheels ship is too old; OpenMP (libgomp) is always there on
    Linux, and the workqueue layer everywhere else. A layer the caller chose
    is kept. This is the one place the choice is made: importing
    :mod:`sss_core` applies it, and a child process gets it with
    ``dict(os.environ, **numba_environment())``.

    Examples
    --------
    >>> import sss_core
    >>> sorted(sss_core.numba_environment())
    ['NUMBA_THREADING_LAYER']
    """
    default = "omp" if sys.platform.startswith("linux") else "workqueue"
    return {"NUMBA_THREADING_LAYER": os.environ.get("NUMBA_THREADING_LAYER") or default}


os.environ.update(numba_environment())  # before any module imports numba



def _installed_version() -> str:
    """The version from the package's metadata (pyproject.toml is its one source).

    A source tree that was never installed reports ``0+unknown``, so a figure or a
    sweep table never claims a release it does not come from.
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sss-explorer")
    except PackageNotFoundError:
        return "0+unknown"


__version__ = _installed_version()

# The public API in one flat namespace (``from sss_core import Pipeline, Animation``), imported on first use
# so that ``import sss_core`` stays light for the CLI and the app's start-up. What a script needs to build a
# scene, run the pipeline, export and show its result, animate it and compare it with other methods; each
# example in ``examples/`` imports only from here (a test checks both).
_EXPORTS: dict[str, str] = {
    # errors
    "SSSInputError": "sss_core.errors",
    "Cancelled": "sss_core.errors",
    # the scene: meshes, models, light, material, the defaults
    "Mesh": "sss_core.geometry.mesh",
    "load_mesh": "sss_core.geometry.mesh",
    "mesh_from_arrays": "sss_core.geometry.mesh",
    "check_and_repair": "sss_core.geometry.mesh",
    "scale_to_mm": "sss_core.geometry.mesh",
    "load_model": "sss_core.geometry.models",
    "load_bunny": "sss_core.geometry.models",
    "load_blobs": "sss_core.geometry.models",
    "find_large_model": "sss_core.geometry.models",
    "Light": "sss_core.lighting.light",
    "MaterialSpec": "sss_core.medium.material",
    "default_scene": "sss_core.scenes.defaults",
    "default_light": "sss_core.scenes.defaults",
    "default_view": "sss_core.scenes.defaults",
    # the pipeline and its parts
    "Pipeline": "sss_core.pipeline",
    "SceneSettings": "sss_core.settings",
    "SceneResult": "sss_core.result",
    "run_scene": "sss_core.pipeline",
    "VoxelGrid": "sss_core.geometry.voxelize",
    "solid_voxelize": "sss_core.geometry.voxelize",
    "OpticalPaths": "sss_core.solver.paths",
    "shortest_optical_paths": "sss_core.solver.paths",
    "trace_path": "sss_core.solver.paths",
    # the soft model: every path at a temperature, and a picked voxel's path density
    "voxel_adjacency": "sss_core.solver.soft_voxels",
    "soft_optical_depth": "sss_core.solver.soft_voxels",
    "path_density": "sss_core.solver.soft_voxels",
    "nearest_occupied_voxel": "sss_core.solver.soft_voxels",
    "check_memory": "sss_core.backends.memory",
    # views and exporters
    "Camera": "sss_core.geometry.camera",
    "default_camera": "sss_core.geometry.camera",
    "framing": "sss_core.geometry.camera",
    "render_image": "sss_core.outputs.render",
    "FrameRenderer": "sss_core.outputs.render",
    "render_png": "sss_core.outputs.render",
    "render_linear_image": "sss_core.geometry.raster",
    "tone_map": "sss_core.shading.radiance",
    "fields_image": "sss_core.outputs.io",
    "surface_mesh": "sss_core.outputs.io",
    "write_fields": "sss_core.outputs.io",
    "write_surface": "sss_core.outputs.io",
    "write_json": "sss_core.outputs.io",
    # objects that move
    "DEFORMERS": "sss_core.geometry.deform",
    "Deformation": "sss_core.geometry.deform",
    "Animation": "sss_core.scenes.animation",
    "AnimationFrame": "sss_core.scenes.animation",
    "AnimationSpec": "sss_core.scenes.animation",
    "occupancy_components": "sss_core.scenes.animation",
    "update_frame": "sss_core.scenes.animation",
    "MovieWriter": "sss_core.outputs.movie",
    "write_movie": "sss_core.outputs.movie",
    # comparison with other methods (its engine, report and command are the public sss_core.compare package: a
    # function called compare here would be shadowed by that package), and plugins that add methods
    "comparison_metrics": "sss_core.analysis.metrics",
    "MethodEstimate": "sss_core.plugins",
    "ProgressCallback": "sss_core.plugins",
    "available_methods": "sss_core.plugins",
    "get_method": "sss_core.plugins",
    "register_method": "sss_core.plugins",
}
# A literal list, so that linters see it; a test keeps it equal to the table.
__all__ = [
    "__version__", "numba_environment", "SSSInputError", "Cancelled", "Mesh", "load_mesh", "mesh_from_arrays",
    "check_and_repair", "scale_to_mm", "load_model", "load_bunny", "load_blobs", "find_large_model", "Light",
    "MaterialSpec", "default_scene", "default_light", "default_view", "Pipeline", "SceneSettings", "SceneResult", "run_scene",
    "VoxelGrid", "solid_voxelize", "OpticalPaths", "shortest_optical_paths", "trace_path",
    "voxel_adjacency", "soft_optical_depth", "path_density", "nearest_occupied_voxel", "check_memory", "Camera",
    "default_camera", "framing", "render_image", "FrameRenderer", "render_png", "render_linear_image", "tone_map", "fields_image",
    "surface_mesh", "write_fields", "write_surface", "write_json", "DEFORMERS", "Deformation", "Animation",
    "AnimationFrame", "AnimationSpec", "occupancy_components", "update_frame", "MovieWriter", "write_movie",
    "comparison_metrics", "MethodEstimate", "ProgressCallback",
    "available_methods", "get_method", "register_method",
]

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports on first use
    from sss_core.analysis.metrics import comparison_metrics
    from sss_core.backends.memory import check_memory
    from sss_core.errors import Cancelled, SSSInputError
    from sss_core.geometry.camera import Camera, default_camera, framing
    from sss_core.geometry.deform import DEFORMERS, Deformation
    from sss_core.geometry.mesh import Mesh, check_and_repair, load_mesh, mesh_from_arrays, scale_to_mm
    from sss_core.geometry.models import find_large_model, load_blobs, load_bunny, load_model
    from sss_core.geometry.raster import render_linear_image
    from sss_core.geometry.voxelize import VoxelGrid, solid_voxelize
    from sss_core.lighting.light import Light
    from sss_core.medium.material import MaterialSpec
    from sss_core.outputs.io import fields_image, surface_mesh, write_fields, write_json, write_surface
    from sss_core.outputs.movie import MovieWriter, write_movie
    from sss_core.outputs.render import FrameRenderer, render_image, render_png
    from sss_core.pipeline import Pipeline, run_scene
    from sss_core.plugins import MethodEstimate, ProgressCallback, available_methods, get_method, register_method
    from sss_core.result import SceneResult
    from sss_core.scenes.animation import Animation, AnimationFrame, AnimationSpec, occupancy_components, update_frame
    from sss_core.scenes.defaults import default_light, default_scene, default_view
    from sss_core.settings import SceneSettings
    from sss_core.shading.radiance import tone_map
    from sss_core.solver.paths import OpticalPaths, shortest_optical_paths, trace_path
    from sss_core.solver.soft_voxels import nearest_occupied_voxel, path_density, soft_optical_depth, voxel_adjacency


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sss_core' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
