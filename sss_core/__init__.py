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

__version__ = "0.1.0"

# The public API in one flat namespace (``from sss_core import Pipeline, Animation``), imported on first use
# so that ``import sss_core`` stays light for the CLI and the app's start-up.
_EXPORTS: dict[str, str] = {
    "SSSInputError": "sss_core.errors",
    "Pipeline": "sss_core.pipeline",
    "SceneSettings": "sss_core.pipeline",
    "SceneResult": "sss_core.pipeline",
    "run_scene": "sss_core.pipeline",
    "Light": "sss_core.light",
    "MaterialSpec": "sss_core.material",
    "load_model": "sss_core.data",
    "load_blobs": "sss_core.data",
    "Camera": "sss_core.camera",
    "default_camera": "sss_core.camera",
    "render_image": "sss_core.render",
    "render_png": "sss_core.render",
    "write_fields": "sss_core.io",
    "write_surface": "sss_core.io",
    "write_json": "sss_core.io",
    "DEFORMERS": "sss_core.deform",
    "Deformation": "sss_core.deform",
    "Animation": "sss_core.animation",
    "AnimationFrame": "sss_core.animation",
    "AnimationSpec": "sss_core.animation",
    "occupancy_components": "sss_core.animation",
    "update_frame": "sss_core.animation",
    "MovieWriter": "sss_core.movie",
    "write_movie": "sss_core.movie",
}
__all__ = [
    "__version__", "numba_environment", "SSSInputError", "Pipeline", "SceneSettings", "SceneResult", "run_scene", "Light", "MaterialSpec",
    "load_model", "load_blobs", "Camera", "default_camera", "render_image", "render_png", "write_fields",
    "write_surface", "write_json", "DEFORMERS", "Deformation", "Animation", "AnimationFrame", "AnimationSpec",
    "occupancy_components", "update_frame", "MovieWriter", "write_movie",
]

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports on first use
    from sss_core.animation import Animation, AnimationFrame, AnimationSpec, occupancy_components, update_frame
    from sss_core.camera import Camera, default_camera
    from sss_core.data import load_blobs, load_model
    from sss_core.deform import DEFORMERS, Deformation
    from sss_core.errors import SSSInputError
    from sss_core.io import write_fields, write_json, write_surface
    from sss_core.light import Light
    from sss_core.material import MaterialSpec
    from sss_core.movie import MovieWriter, write_movie
    from sss_core.pipeline import Pipeline, SceneResult, SceneSettings, run_scene
    from sss_core.render import render_image, render_png


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sss_core' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
