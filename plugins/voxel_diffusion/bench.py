"""``python -m plugins.voxel_diffusion.bench``: voxel diffusion's frame times beside the Dijkstra solve and tet-diffusion.

Everything is measured in one process on one scene, so the figures can be
compared with each other even on a noisy shared machine (report the ratios):

- ``dijkstra_solve_ms``: the pipeline's solve stage after a light change
  (the shortest paths, three channels), median over the relit frames;
- ``voxel_first_frame_ms``: voxel diffusion on a new grid (assembly,
  multigrid set-up, solve): what every frame of a deforming object costs;
  ``voxel_first_frame_cg_ms`` the same with the Jacobi solver, no set-up;
- ``voxel_relight_ms``: a frame in which only the light moved (matrices and
  hierarchies kept, warm start), median, with its ``solve`` part;
- ``tet_ms``: tet-diffusion on the same scene with its tetrahedral mesh
  already in the cache (the second of two runs), with its ``solve`` part.

Multithreaded BLAS is slow on a loaded machine; the line ``blas_threads``
says what ``OPENBLAS_NUM_THREADS`` was (set it to 1 before starting Python
to measure with one BLAS thread).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from dataclasses import replace
from typing import Any, NoReturn

from plugins.voxel_diffusion.method import VoxelDiffusionMethod
from sss_core.bench import machine_info
from sss_core.cli_types import resolution, whole
from sss_core.errors import SSSInputError
from sss_core.light import Light
from sss_core.pipeline import Pipeline, SceneSettings


def _milliseconds(start: float) -> float:
    return (time.perf_counter() - start) * 1000.0


def benchmark(model: str, resolution: int, *, frames: int = 4, tet: bool = True) -> dict[str, Any]:
    """The figures of the module docstring for ``model`` at ``resolution``."""
    settings = SceneSettings(model=model, resolution=resolution)
    pipeline = Pipeline()
    scene = pipeline.update(settings)
    figures: dict[str, Any] = {"model": model, "resolution": resolution, "grid_shape": list(scene.grid.shape),
                               "occupied_voxels": scene.grid.n_occupied}
    method = VoxelDiffusionMethod()
    start = time.perf_counter()
    first = method.estimate(scene, options={"volume": False})
    figures["voxel_first_frame_ms"] = _milliseconds(start)
    figures["voxel_first_frame_stages_ms"] = first.timings_ms
    start = time.perf_counter()
    VoxelDiffusionMethod().estimate(scene, options={"volume": False, "solver": "cg"})
    figures["voxel_first_frame_cg_ms"] = _milliseconds(start)
    relight, relight_solve, dijkstra, iterations = [], [], [], []
    for frame in range(frames):
        angle = 0.15 * (frame + 1)
        scene = pipeline.update(replace(settings, light=Light(direction=(-1.0, angle, 0.5 * angle))))
        dijkstra.append(scene.timings_ms["solve"])
        start = time.perf_counter()
        estimate = method.estimate(scene, options={"volume": False})
        relight.append(_milliseconds(start))
        relight_solve.append(estimate.timings_ms["solve"])
        iterations.append(estimate.info["iterations"])
    figures.update({
        "dijkstra_solve_ms": statistics.median(dijkstra),
        "voxel_relight_ms": statistics.median(relight),
        "voxel_relight_solve_ms": statistics.median(relight_solve),
        "voxel_relight_iterations": iterations,
        "voxel_relight_stages_ms": estimate.timings_ms,
    })
    figures["voxel_relight_over_dijkstra_solve"] = figures["voxel_relight_ms"] / figures["dijkstra_solve_ms"]
    if tet:
        from plugins.tet_diffusion import TetDiffusionMethod

        TetDiffusionMethod().estimate(scene, options={"volume": False})  # mesh it (or read it from the cache)
        start = time.perf_counter()
        estimate = TetDiffusionMethod().estimate(scene, options={"volume": False})
        figures["tet_ms"] = _milliseconds(start)
        figures["tet_solve_ms"] = estimate.timings_ms["solve"]
        figures["tet_vertices"] = estimate.info["tet_vertices"]
        figures["tet_over_voxel_relight"] = figures["tet_ms"] / figures["voxel_relight_ms"]
    return figures


class _Parser(argparse.ArgumentParser):
    """A usage error in one sentence on stderr and exit status 2, as the ``sss`` commands do."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message[0].upper() + message[1:]}; see '{self.prog} --help'.\n")
        raise SystemExit(2)


def main(argv: list[str] | None = None) -> int:
    """Print the figures as JSON; one sentence and exit status 2 for bad input."""
    parser = _Parser(prog="python -m plugins.voxel_diffusion.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--model", default="bunny", help="built-in model name or mesh file (default: bunny)")
    parser.add_argument("--resolution", type=resolution, default=128, help="voxels along the longest side")
    parser.add_argument("--frames", type=whole(1, 100, "frames"), default=4, help="relit frames to time")
    parser.add_argument("--no-tet", action="store_true", help="leave tet-diffusion out")
    args = parser.parse_args(argv)
    try:
        figures = benchmark(args.model, args.resolution, frames=args.frames, tet=not args.no_tet)
    except SSSInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    info = {**machine_info(), "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default")}
    print(json.dumps({"machine": info, **figures}, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
