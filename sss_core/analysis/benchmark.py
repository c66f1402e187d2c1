"""``sss bench``: per-stage figures of the method beside scipy's Dijkstra on the same graph.

For each model and resolution:

- ``full_ms``: every stage from the mesh in memory (check, scale, voxelize,
  material, shadow map, seeds, solve, shade); the file read is ``load_ms``.
- ``relight_ms``: a light change (shadow map, seeds, solve, shade), each
  repeat with a new light direction.
- ``solve_ms``: our exact solver, all three channels, on the row's stencil
  (``sss bench --neighbourhoods 26,98,290`` times several in one run).
- ``spreading_ms``: the ``spreading`` radiance model's step on a frame, on
  the same paths: the surface shell the vertices read
  (:func:`sss_core.shading.spreading.spreading_depth`), and
  ``spreading_solve_vs_paper`` = (solve + spreading) / solve, the model's
  cost beside the paper model's, measured in the same run.
- ``soft_ms`` (with ``--radiance-model soft``): the soft model's D_T at
  ``--temperature`` on the same paths, all three channels
  (:func:`sss_core.solver.soft_voxels.soft_optical_depth`), what a change of T costs
  (the rows laid out without T kept, :class:`sss_core.solver.soft_solve.SoftRows`, as the window keeps them);
  ``soft_first_ms`` the first solve on the paths, which lays the rows out (a light change's soft step);
  ``soft_graph_ms`` builds its graph, once per grid and stencil; and
  ``soft_sweeps`` the most sweeps a channel took. A light's colour or
  intensity change reuses D_T (``shade_ms`` of such a change is the
  ``paper`` model's).
- ``scipy_solve_ms``: ``scipy.sparse.csgraph.dijkstra`` from the virtual
  super-source on the same graph, all three channels one after the other;
  building the scipy matrix is not counted (``scipy_build_ms``).
- ``max_rel_diff_vs_scipy``: the largest relative difference of optical depth.
- ``backend``: what ran the stages (``--backend cpu|gpu|auto`` resolved on this
  machine; :mod:`sss_core.backends.gpu`). On ``gpu`` each stage's time includes waiting
  for its kernels, and the warm-up run also compiles or loads numba-cuda's.

Every figure is the median over ``repeats`` runs (scipy: over
``min(repeats, 3)``, since it is the slow part of a benchmark). One full run
before the timed ones loads or compiles the numba kernels for the scene's
array layouts, so no figure includes compile time. ``peak_rss_mb`` is the
process's peak resident memory (``ru_maxrss``) after the row's own runs,
before the scipy baseline; it only ever grows within one command, so measure
a large grid in a command of its own.
"""

from __future__ import annotations

import os
import platform
import resource
import statistics
import time
from dataclasses import replace
from typing import Any

import numpy as np

from sss_core.geometry.models import load_model
from sss_core.medium.optics import check_eta
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.shading.spreading import seed_flux, spreading_depth, surface_shell


def machine_info() -> dict[str, Any]:
    """What the figures were measured on."""
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            for line in info:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "numba_threads": numba.get_num_threads(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def _light_directions(count: int) -> list[tuple[float, float, float]]:
    angles = np.linspace(0.0, np.pi / 2, count, endpoint=False) + 0.3
    return [(float(-np.cos(a)), float(np.sin(a) * 0.5), float(np.sin(a))) for a in angles]


def scipy_baseline(settings: SceneSettings, pipeline: Pipeline, repeats: int) -> dict[str, float]:
    """scipy's dijkstra on the graph of the pipeline's current result, timed per solve."""
    from scipy.sparse.csgraph import dijkstra

    from sss_core.solver.graph import scipy_graph

    result = pipeline.update(settings)
    grid, seeds = result.grid, result.seeds
    ours = result.paths.depth_by_channel.reshape(3, -1)
    build_ms, solve_ms, worst = [], [], 0.0
    matrices = []
    start = time.perf_counter()
    for channel in range(3):
        matrices.append(scipy_graph(grid.occupancy, result.kappa, grid.voxel_size, seeds.voxel_index,
                                    seeds.initial_depth, neighbourhood=settings.neighbourhood, channel=channel))
    build_ms.append((time.perf_counter() - start) * 1000.0)
    for _ in range(max(1, min(repeats, 3))):
        start = time.perf_counter()
        depths = [dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0 for matrix, _ in matrices]
        solve_ms.append((time.perf_counter() - start) * 1000.0)
    for channel, (depth, (_, nodes)) in enumerate(zip(depths, matrices, strict=False)):
        mine = ours[channel, nodes]
        finite = np.isfinite(depth)
        if not np.array_equal(finite, np.isfinite(mine)):
            worst = float("inf")
            continue
        if finite.any():
            rel = np.abs(mine[finite] - depth[finite]) / np.maximum(np.abs(depth[finite]), 1e-12)
            worst = max(worst, float(rel.max()))
    return {
        "scipy_build_ms": statistics.median(build_ms),
        "scipy_solve_ms": statistics.median(solve_ms),
        "max_rel_diff_vs_scipy": worst,
        "edges": int(matrices[0][0].nnz - len(seeds)),
    }


def benchmark_one(base: SceneSettings, model: str, resolution: int, *, repeats: int = 5,
                  scipy: bool = True) -> dict[str, Any]:
    """Figures for one model and resolution."""
    start = time.perf_counter()
    raw = load_model(model)
    load_ms = (time.perf_counter() - start) * 1000.0
    settings = replace(base, model=model, resolution=resolution)
    full: list[float] = []
    stages: dict[str, list[float]] = {name: [] for name in ("mesh", "grid", "material", "kappa", "medium", "shadow",
                                                           "seeds", "solve", "shade")}
    warm_up = Pipeline()
    warm_up.set_mesh(model, raw)
    warm_up.update(settings)
    del warm_up
    pipeline = Pipeline()
    for _ in range(repeats):
        pipeline = Pipeline()
        pipeline.set_mesh(model, raw)
        result = pipeline.update(settings)
        full.append(result.timings_ms["total"])
        for name in ("mesh", "grid", "material", "kappa", "medium"):
            stages[name].append(result.timings_ms[name])
    relight = []
    for direction in _light_directions(repeats + 1)[1:]:
        result = pipeline.update(replace(settings, light=replace(settings.light, kind="directional", direction=direction)))
        relight.append(result.timings_ms["total"])
        for name in ("shadow", "seeds", "solve", "shade"):
            stages[name].append(result.timings_ms[name])
    spreading = []
    shell = surface_shell(result.grid.occupancy)  # made once per grid, as the pipeline keeps it
    for _ in range(repeats):  # the spreading model's step on a frame (the surface shell), beside the solve it follows
        start = time.perf_counter()
        spreading_depth(result.paths, result.seeds.voxel_index, result.seeds.initial_depth, result.material,
                        eta=check_eta(settings.material.eta),
                        seed_flux=seed_flux(result.shadow_map, result.settings.light, result.seeds.hits),
                        voxel_size=result.grid.voxel_size,
                        voxels=shell, neighbourhood=settings.neighbourhood)
        spreading.append((time.perf_counter() - start) * 1000.0)
    soft: dict[str, Any] = {}
    if settings.radiance_model == "soft":
        soft = _soft_figures(result, repeats)
    row: dict[str, Any] = {
        "model": model,
        "resolution": resolution,
        "grid_shape": list(result.grid.shape),
        "voxel_size_mm": result.grid.voxel_size,
        "occupied_voxels": result.grid.n_occupied,
        "seeds": len(result.seeds),
        "neighbourhood": settings.neighbourhood,
        "material": str(settings.material),
        "solver": result.paths.algorithm,
        "backend": result.backend,
        "repeats": repeats,
        "load_ms": load_ms,
        "full_ms": statistics.median(full),
        "relight_ms": statistics.median(relight),
        **{f"{name}_ms": statistics.median(values) for name, values in stages.items()},
        "spreading_ms": statistics.median(spreading),
        **soft,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "machine": machine_info(),
    }
    row["spreading_solve_vs_paper"] = (row["solve_ms"] + row["spreading_ms"]) / row["solve_ms"]
    if scipy:
        row.update(scipy_baseline(result.settings, pipeline, repeats))
        row["speedup_vs_scipy"] = row["scipy_solve_ms"] / row["solve_ms"]
    return row


def _soft_figures(result: Any, repeats: int) -> dict[str, Any]:
    """The soft model's graph build and D_T solve on a result's paths, medians over ``repeats``."""
    from sss_core.solver import soft as soft_paths
    from sss_core.solver import soft_solve, soft_voxels

    start = time.perf_counter()
    adjacency = soft_voxels.voxel_adjacency(result.grid.occupancy, result.grid.voxel_size,
                                           neighbourhood=result.settings.neighbourhood)
    graph_ms = (time.perf_counter() - start) * 1000.0
    temperature = result.settings.temperature
    # The first solve on these paths lays the rows out (what a light change costs besides the exact solve); the
    # next ones, with the rows kept, are what a change of T alone costs (the window's slider).
    rows = soft_solve.SoftRows()
    times = []
    first_ms = 0.0
    for repeat in range(repeats + 1):
        start = time.perf_counter()
        soft_voxels.soft_optical_depth(adjacency, result.attenuation, result.paths, result.seeds.voxel_index,
                                      result.seeds.initial_depth, temperature=temperature, rows=rows)
        elapsed = (time.perf_counter() - start) * 1000.0
        if repeat == 0:
            first_ms = elapsed
        else:
            times.append(elapsed)
    sweeps = 0
    if temperature > 0:
        graph = adjacency.graph(result.attenuation)
        nodes, exact = soft_voxels._voxel_inputs(adjacency, result.paths, result.seeds.voxel_index)
        values = soft_paths._seed_values(result.seeds.initial_depth, len(nodes), graph.cost.shape[0])
        sweeps = max(part.sweeps for part in soft_paths._forward(graph, nodes, values, temperature, exact[0],
                                                                    exact[1], soft_solve.DEFAULT_TOLERANCE))
    return {"temperature": temperature, "soft_ms": statistics.median(times), "soft_first_ms": first_ms,
            "soft_graph_ms": graph_ms, "soft_sweeps": sweeps}


def run_benchmarks(base: SceneSettings, *, models: list[str], resolutions: list[int], repeats: int = 5,
                   scipy: bool = True, neighbourhoods: list[int] | None = None) -> list[dict[str, Any]]:
    """Figures for every model × resolution × stencil (``neighbourhoods``, default the base settings' one).

    The stencils of one model and resolution are timed one after the other in
    the same run, so their ratios are what to compare on a shared machine.
    """
    if repeats < 1:
        from sss_core.errors import SSSInputError

        raise SSSInputError(f"--repeats must be at least 1; got {repeats}.")
    stencils = [base.neighbourhood] if neighbourhoods is None else neighbourhoods
    return [benchmark_one(replace(base, neighbourhood=stencil), model, resolution, repeats=repeats, scipy=scipy)
            for model in models for resolution in resolutions for stencil in stencils]


def format_table(rows: list[dict[str, Any]]) -> str:
    """The figures as a fixed-width table.

    Examples
    --------
    >>> from sss_core.analysis.benchmark import format_table
    >>> row = {"model": "box", "resolution": 8, "full_ms": 12.3, "solve_ms": 1.0,
    ...        "machine": {"cpu": "x", "cores": 2, "numba_threads": 2}, "repeats": 1}
    >>> print(format_table([row]).splitlines()[0].split()[:5])
    ['model', 'backend', 'resolution', 'neighbourhood', 'occupied_voxels']
    """
    columns = [
        ("model", "{}"), ("backend", "{}"), ("resolution", "{}"), ("neighbourhood", "{}"), ("occupied_voxels", "{}"), ("seeds", "{}"),
        ("full_ms", "{:.0f}"),
        ("grid_ms", "{:.1f}"), ("relight_ms", "{:.0f}"), ("shadow_ms", "{:.1f}"), ("seeds_ms", "{:.1f}"),
        ("solve_ms", "{:.0f}"), ("shade_ms", "{:.1f}"), ("spreading_ms", "{:.0f}"), ("spreading_solve_vs_paper", "{:.2f}"),
        ("temperature", "{:g}"), ("soft_ms", "{:.0f}"), ("soft_first_ms", "{:.0f}"), ("soft_graph_ms", "{:.0f}"), ("soft_sweeps", "{}"),
        ("scipy_solve_ms", "{:.0f}"), ("speedup_vs_scipy", "{:.2f}"),
        ("max_rel_diff_vs_scipy", "{:.1e}"), ("peak_rss_mb", "{:.0f}"),
    ]
    header = [name for name, _ in columns]
    body = [[fmt.format(row[name]) if name in row else "-" for name, fmt in columns] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=False))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=False)) for r in body]
    if rows:
        m = rows[0]["machine"]
        lines.append(f"machine: {m['cpu']}, {m['cores']} cores, numba threads {m['numba_threads']}, "
                     f"medians of {rows[0]['repeats']} repeats (ms)")
    return "\n".join(lines)

