"""SSS Explorer's core: translucency by shortest optical paths on a voxel graph.

GUI-free: mesh, voxelize, material, light, graph, paths, radiance, pipeline,
io, render, compare, plugins and the ``sss`` command. See ``DESIGN.md``.
"""

from __future__ import annotations

import os
import sys

# numba's default threading layer probes TBB first and warns when the TBB that other wheels ship is too
# old; OpenMP (libgomp) is always there on Linux, and the workqueue layer everywhere else.
os.environ.setdefault("NUMBA_THREADING_LAYER", "omp" if sys.platform.startswith("linux") else "workqueue")

__version__ = "0.1.0"
