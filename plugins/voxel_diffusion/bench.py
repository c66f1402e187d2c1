"""``python -m plugins.voxel_diffusion.bench``: voxel diffusion's frame times beside the Dijkstra solve and tet-diffusion.

Everything is measured in one process on one scene, so the figures can be
compared with each other even on a noisy shared machine (report the ratios).
The numba kernels are loaded first on a tiny scene, so no figure holds a
compilation. For the first solver of ``--solver`` (default ``multigrid``):

- ``dijkstra_solve_ms``: the pipeline's solve stage after a light change
  (the shortest paths, three channels), median over the relit frames;
- ``voxel_first_frame_ms``: voxel diffusion on a new grid (assembly,
  multigrid set-up, solve, by a fresh method instance): what every frame of
  a deforming object costs, median of ``--new-grids`` runs, with its stages;
- ``voxel_relight_ms``: a frame in which only the light moved (matrices and
  hierarchies kept, warm start), median, with its ``solve`` part and the CG
  iterations of each channel;
- ``solvers``: the same first-frame and relight figures for every solver
  named (``--solver multigrid amg cg`` times the old ones beside it);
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

import numpy as np

from plugins.voxel_diffusion.method import VoxelDiffusionMethod
from plugins.voxel_diffusion.solver import LINEAR_SOLVERS
from sss_core.analysis.benchmark import machine_info
from sss_core.commands.arguments import resolution, whole
from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light
from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings


def _milliseconds(start: float) -> float:
    return (time.perf_counter() - start) * 1000.0


def _voxel_figures(pipeline: Pipeline, settings: SceneSettings, solver: str, frames: int,
                   new_grids: int) -> tuple[dict[str, Any], list[float], SceneResult]:
    """For one solver: first frames on a new grid (fresh instances) and relit frames, each after its
    pipeline update as an application would run them; with the Dijkstra solve of each relit frame, and
    the last scene."""
    options = {"volume": False, "solver": solver}
    scene = pipeline.update(settings)
    first_frames, first_stages = [], []
    for _ in range(new_grids):
        start = time.perf_counter()
        first_stages.append(VoxelDiffusionMethod().estimate(scene, options=options).timings_ms)
        first_frames.append(_milliseconds(start))
    method = VoxelDiffusionMethod()
    method.estimate(scene, options=options)
    relight, relight_solve, iterations, dijkstra, stages = [], [], [], [], {}
    for frame in range(frames):
        angle = 0.15 * (frame + 1)
        scene = pipeline.update(replace(settings, light=Light(direction=(-1.0, angle, 0.5 * angle))))
        dijkstra.append(scene.timings_ms["solve"])
        start = time.perf_counter()
        estimate = method.estimate(scene, options=options)
        relight.append(_milliseconds(start))
        relight_solve.append(estimate.timings_ms["solve"])
        iterations.append(estimate.info["iterations"])
        stages = estimate.timings_ms
    middle = int(np.argsort(first_frames)[len(first_frames) // 2])
    figures = {"voxel_first_frame_ms": statistics.median(first_frames), "voxel_first_frame_stages_ms": first_stages[middle],
               "voxel_relight_ms": statistics.median(relight), "voxel_relight_solve_ms": statistics.median(relight_solve),
               "voxel_relight_iterations": iterations, "voxel_relight_stages_ms": stages}
    return figures, dijkstra, scene


def benchmark(model: str, resolution: int, *, frames: int = 4, tet: bool = True,
              solvers: tuple[str, ...] = ("multigrid",), new_grids: int = 3) -> dict[str, Any]:
    """The figures of the module docstring for ``model`` at ``resolution``."""
    settings = SceneSettings(model=model, resolution=resolution)
    pipeline = Pipeline()
    warm_up = Pipeline().update(replace(settings, resolution=16, shadow_map_resolution=32))  # has levels
    for solver in solvers:  # load every kernel from numba's cache before anything is timed
        VoxelDiffusionMethod().estimate(warm_up, options={"volume": False, "solver": solver})
    per_solver, dijkstra = {}, []
    for solver in solvers:
        per_solver[solver], solves, scene = _voxel_figures(pipeline, settings, solver, frames, new_grids)
        dijkstra.extend(solves)
    grid = scene.grid
    figures: dict[str, Any] = {"model": model, "resolution": resolution, "grid_shape": list(grid.shape),
                               "occupied_voxels": grid.n_occupied, "dijkstra_solve_ms": statistics.median(dijkstra)}
    figures.update({"solver": solvers[0], **per_solver[solvers[0]], "solvers": per_solver})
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
    parser.add_argument("--new-grids", type=whole(1, 20, "new grids"), default=3,
                        help="first frames on a new grid to time (median)")
    parser.add_argument("--solver", nargs="+", choices=LINEAR_SOLVERS, default=["multigrid"],
                        help="solvers to time; the first one's figures are the top-level ones")
    parser.add_argument("--no-tet", action="store_true", help="leave tet-diffusion out")
    args = parser.parse_args(argv)
    try:
        figures = benchmark(args.model, args.resolution, frames=args.frames, tet=not args.no_tet,
                            solvers=tuple(args.solver), new_grids=args.new_grids)
    except SSSInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    info = {**machine_info(), "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default")}
    print(json.dumps({"machine": info, **figures}, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
