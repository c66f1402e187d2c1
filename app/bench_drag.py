"""Benchmark: how many new images per second the real window shows during a continuous light drag.

Opens the explorer's main window (under a private Xvfb when there is no
display), waits for the first result, then drags the light handle with
scripted mouse events at 60 Hz for ``--seconds`` seconds, sweeping it across
the view. It prints the new images per second (results computed *and* put on
screen while the drag lasted), and per image shown, the mean compute time (the
pipeline's stages) and the mean draw time on the GUI thread, split into
prepare (updating the actors' data), render (VTK) and compose (Qt composing the
window and swapping its buffers, from the buffer-swap signal). Compute and
draw overlap (the engine computes the next result while the GUI draws this
one), so images per second is about 1 / max(compute, draw) when the two do not
fight over the CPU. It also prints how many requests were dropped as stale,
how many results were replaced by a newer one before they were drawn, and the
load average before and after.

While dragging, the window shows a coarser preview where the grid allows one
(:func:`app.qt.bridge.preview_resolution`; ``--no-preview`` turns it off, as the
Light section's checkbox does). The figures say which grids were shown during
the drag, how many of those results had to voxelize (the preview grid's first
one; none after it while both grids stay cached), the grid on screen once the
drag has ended (``final_resolution``) and how long the full-resolution image
took to replace the preview. ``--json`` prints them all, ``rate`` being the
new images per second during the drag.

Run: ``python -m app.bench_drag --resolution 64``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from typing import Any

import numpy as np


def _display_xy(plotter: Any, point: np.ndarray) -> tuple[int, int]:
    renderer = plotter.renderer
    renderer.SetWorldPoint(float(point[0]), float(point[1]), float(point[2]), 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    return int(round(x)), int(round(y))


def _thread_cpu_s() -> dict[int, tuple[str, float]]:
    """CPU seconds (user + system) so far of each thread of this process, with its name (Linux; {} elsewhere)."""
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    threads: dict[int, tuple[str, float]] = {}
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return threads
    for task in tasks:
        try:
            with open(f"/proc/self/task/{task}/comm") as comm, open(f"/proc/self/task/{task}/stat") as stat:
                name = comm.read().strip()
                fields = stat.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the thread ended meanwhile
        threads[int(task)] = (name, (int(fields[11]) + int(fields[12])) / ticks)
    return threads


def _cpu_by_role(before: dict[int, tuple[str, float]], after: dict[int, tuple[str, float]],
                 images: int) -> dict[str, float]:
    """CPU milliseconds per image shown, by what the threads do.

    ``gui``: the main thread (Qt, VTK's render calls, the render layer); ``opengl``: software OpenGL's rasterizer
    threads (llvmpipe); ``compute``: the other threads Python started (the engine's, numba's workers); ``other``:
    the rest (Qt's X connection). Robust to other processes' load, which inflates wall times.
    """
    roles = {"gui": 0.0, "opengl": 0.0, "compute": 0.0, "other": 0.0}
    main = os.getpid()
    for tid, (name, seconds) in after.items():
        spent = seconds - before.get(tid, (name, 0.0))[1]
        if tid == main:
            role = "gui"
        elif name.startswith("llvmpipe"):
            role = "opengl"
        elif name.startswith(("python", "numba")):
            role = "compute"
        else:
            role = "other"
        roles[role] += spent
    return {role: round(1000.0 * seconds / max(images, 1), 1) for role, seconds in roles.items()}


#: However slow the machine, a drag that waits for images (``min_images``) gives up after this many seconds.
MAX_DRAG_S = 300.0


def run(resolution: int = 64, seconds: float = 6.0, rate_hz: float = 60.0, window_size: tuple[int, int] = (1280, 800),
        model: str = "bunny", drag_quality: bool = True, *, min_images: int = 0, min_moves: int = 0,
        preview: bool = True, preview_floor: int | None = None) -> dict[str, Any]:
    """Drag the light handle and measure; returns the figures as a dict.

    The drag lasts ``seconds``, and beyond them until ``min_images`` new images have been shown and ``min_moves``
    mouse moves sent during it (a test's condition: it then holds however the machine stalls, instead of
    depending on what fits in a time window), but at most :data:`MAX_DRAG_S`; the figures count the whole drag.
    ``preview`` is the Light section's "Coarser preview while dragging"; ``preview_floor`` the coarsest preview grid
    (:data:`app.qt.bridge.PREVIEW_MIN_RESOLUTION` by default).
    """
    from dataclasses import replace

    from qtpy import QtCore, QtWidgets

    from app.main_window import MainWindow
    from app.state import default_settings

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = MainWindow(replace(default_settings(resolution), model=model))
    window.bridge.drag_quality = drag_quality
    window.state.view.drag_preview = preview
    if preview_floor is not None:
        window.bridge.preview_floor = preview_floor
    window.resize(*window_size)
    window.show()
    if not window.wait_for_result(300):
        raise RuntimeError("The first result did not arrive within 5 minutes.")
    plotter = window.plotter
    # Warm the light-dependent stages (numba kernels, caches) before measuring.
    window.state.update_light(direction=(0.3, 0.9, 0.3))
    window.wait_for_result(60)
    window.state.update_light(direction=(0.26, 0.92, 0.28))
    window.wait_for_result(60)
    for _ in range(10):
        app.processEvents()
    view = plotter.window_size
    if min(view) < 200:
        raise RuntimeError(f"The 3D view is only {view[0]} x {view[1]} pixels in a {window_size[0]} x "
                           f"{window_size[1]} window (the docks take the rest); give the window more room.")
    widget = window.renderer.light_widget
    start_xy = _display_xy(plotter, np.asarray(widget.GetCenter()))
    width, _ = plotter.window_size
    iren = plotter.iren
    iren._mouse_left_button_press(*start_xy)
    if not window.state.dragging:
        raise RuntimeError("The scripted press did not grab the light handle.")
    timings: list[dict[str, float]] = []
    maps: set[int] = set()
    grids: set[int] = set()
    engine = window.bridge.engine
    voxelized_before = engine.stages_started["grid"]
    clock = window.renderer.clock
    completed_before = window.bridge.engine.completed
    load_before = os.getloadavg()[0]
    cpu_before = _thread_cpu_s()

    def seen(result: Any) -> None:
        timings.append(dict(result.timings_ms))
        maps.add(int(result.shadow_map.data.shape[0]))
        if window.state.dragging:  # not the full-resolution result asked for at the release
            grids.add(int(result.settings.resolution))

    window.state.result_changed.connect(seen)
    span = 0.6 * width
    moves = [0]
    t0 = time.perf_counter()

    loop = QtCore.QEventLoop()

    def move() -> None:
        # The hand's position is a function of time (a smooth back-and-forth sweep across the view). Mouse moves
        # arrive as timer events, so while the GUI is busy they wait in the queue and coalesce, as real ones do.
        now = time.perf_counter() - t0
        if now >= seconds and (now >= MAX_DRAG_S or (
                moves[0] >= min_moves and sum(image.shown_at >= t0 for image in clock.images) >= min_images)):
            loop.quit()
            return
        phase = np.sin(2.0 * np.pi * now / seconds)
        x = int(start_xy[0] - span / 2 * phase)
        iren._mouse_move(x, start_xy[1] + int(40 * np.sin(6.0 * np.pi * now / seconds)))
        moves[0] += 1

    timer = QtCore.QTimer()
    timer.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
    timer.setInterval(max(1, int(round(1000.0 / rate_hz))))
    timer.timeout.connect(move)
    timer.start()
    loop.exec()
    timer.stop()
    steps = moves[0]
    voxelized = engine.stages_started["grid"] - voxelized_before
    t_end = time.perf_counter()
    cpu_after = _thread_cpu_s()
    elapsed = t_end - t0
    completed = window.bridge.engine.completed - completed_before
    accepted = len(timings)
    shown = [image for image in clock.images if t0 <= image.shown_at <= t_end]
    during = len(shown)
    released = time.perf_counter()
    iren._mouse_left_button_release()
    window.wait_for_result(600)
    to_full = time.perf_counter() - released
    voxelized_after = engine.stages_started["grid"] - voxelized_before - voxelized
    window.state.result_changed.disconnect(seen)
    stages: dict[str, float] = {}
    for name in ("shadow", "seeds", "solve", "shade", "total"):
        values = [t[name] for t in timings if name in t]
        if values:
            stages[name] = round(statistics.mean(values), 1)

    def mean(values: list[float]) -> float:
        return round(statistics.mean(values), 1) if values else 0.0

    draw = {
        "prepare": mean([image.prepare_ms for image in shown]),
        "render": mean([image.render_ms for image in shown]),
        "compose": mean([image.compose_ms for image in shown]),
        "total": mean([image.draw_ms for image in shown]),
    }
    figures = {
        "resolution": resolution,
        "model": model,
        "window": list(window_size),
        "drag_quality": drag_quality,
        "shadow_map_during_drag": sorted(maps),
        "shadow_map_after_drag": int(window.state.result.shadow_map.data.shape[0]),
        "preview": preview,
        "resolutions_during_drag": sorted(grids),
        # Voxelizations the engine started during the drag (the preview grid's first one): both grids stay cached.
        "voxelizations_during_drag": voxelized,
        "final_resolution": int(window.state.result.settings.resolution),
        # From the release until the full-resolution image is on screen (it replaces the last preview).
        "seconds_to_final_image": round(to_full, 2),
        # Voxelizations after the release, for the full-resolution image (none: its grid stayed cached).
        "voxelizations_after_drag": voxelized_after,
        "input_events": steps,
        "seconds": round(elapsed, 2),
        "updates": during,
        "updates_per_second": round(during / elapsed, 2),
        "rate": round(during / elapsed, 2),
        "results_computed": completed,
        # Results that arrived while the GUI was still drawing an older one and were replaced before being drawn.
        "results_not_drawn": max(accepted - during, 0),
        "dropped_requests": window.bridge.engine.dropped,
        "mean_stage_ms": stages,
        "mean_compute_ms": mean([image.compute_ms for image in shown]),
        "mean_draw_ms": draw["total"],
        "draw_ms": draw,
        "cpu_ms_per_image": _cpu_by_role(cpu_before, cpu_after, during),
        "load_average_before": round(load_before, 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpu_count": os.cpu_count(),
    }
    window.close()
    return figures


def responsiveness(resolution: int = 128, light_moves: int = 5) -> dict[str, Any]:
    """While the window recomputes at ``resolution`` (a re-voxelization, then light moves), how long can the GUI
    thread go without running its event loop? Measured with a 10 ms Qt timer; returns the longest gap in ms."""
    from dataclasses import replace

    from qtpy import QtCore, QtWidgets

    from app.main_window import MainWindow
    from app.state import default_settings, direction_from_angles

    QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = MainWindow(replace(default_settings(64)))
    window.resize(1280, 800)
    window.show()
    window.wait_for_result(300)
    ticks: list[float] = []
    timer = QtCore.QTimer()
    timer.setInterval(10)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    t0 = time.perf_counter()
    window.state.update_settings(resolution=resolution)
    window.wait_for_result(600)
    first = time.perf_counter() - t0
    for step in range(light_moves):
        window.state.update_light(direction=direction_from_angles(75.0 + 15.0 * (step + 1), 25.0))
        window.wait_for_result(600)
    total = time.perf_counter() - t0
    timer.stop()
    gaps = np.diff(np.asarray(ticks)) * 1000.0
    figures = {
        "resolution": resolution,
        "first_result_s": round(first, 2),
        "seconds": round(total, 2),
        "longest_event_loop_gap_ms": round(float(gaps.max()), 1) if len(gaps) else None,
        "median_gap_ms": round(float(np.median(gaps)), 1) if len(gaps) else None,
    }
    window.close()
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.bench_drag", description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--rate", type=float, default=60.0, help="mouse events per second")
    parser.add_argument("--model", default="bunny")
    parser.add_argument("--full-quality", action="store_true", help="keep the full shadow map while dragging")
    parser.add_argument("--no-preview", action="store_true",
                        help="keep the full grid while dragging (no coarser preview)")
    parser.add_argument("--preview-floor", type=int, metavar="RESOLUTION",
                        help="the coarsest preview grid (default 48: R below 96 has no preview)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON only")
    parser.add_argument("--responsiveness", type=int, metavar="RESOLUTION",
                        help="instead, measure the longest GUI stall while recomputing at this resolution")
    args = parser.parse_args(argv)
    from app.display import Xvfb, has_display

    xvfb = None
    if not has_display():
        # The server ends by itself when Qt disconnects at exit.
        xvfb = Xvfb(end_with_last_client=True)
        xvfb.start()
    if args.responsiveness:
        figures = responsiveness(args.responsiveness)
        print(json.dumps(figures) if args.json else
              f"resolution {figures['resolution']}: first result in {figures['first_result_s']} s; the GUI event "
              f"loop never waited longer than {figures['longest_event_loop_gap_ms']} ms "
              f"(median {figures['median_gap_ms']} ms)")
        return 0
    figures = run(args.resolution, args.seconds, args.rate, model=args.model, drag_quality=not args.full_quality,
                  preview=not args.no_preview, preview_floor=args.preview_floor)
    if args.json:
        print(json.dumps(figures))
    else:
        draw = figures["draw_ms"]
        stages = ", ".join(f"{name} {ms}" for name, ms in figures["mean_stage_ms"].items() if name != "total")
        print(f"{figures['updates_per_second']:.1f} images/s at resolution {args.resolution} "
              f"({figures['updates']} new images in {figures['seconds']} s of dragging; "
              f"{figures['results_computed']} results computed, {figures['results_not_drawn']} replaced before "
              f"drawn; {figures['input_events']} mouse moves, {figures['dropped_requests']} stale requests dropped)")
        print(f"per image: compute {figures['mean_compute_ms']} ms ({stages}); draw {draw['total']} ms "
              f"(prepare {draw['prepare']}, render {draw['render']}, compose {draw['compose']})")
        cpu = figures["cpu_ms_per_image"]
        print(f"CPU per image: compute {cpu['compute']} ms, GUI thread {cpu['gui']} ms, software OpenGL threads "
              f"{cpu['opengl']} ms, other {cpu['other']} ms")
        shown = ", ".join(f"R={r}" for r in figures["resolutions_during_drag"]) or "none"
        print(f"grids shown during the drag: {shown} ({figures['voxelizations_during_drag']} voxelized); after it "
              f"R={figures['final_resolution']}, on screen {figures['seconds_to_final_image']} s after the release")
        print(f"load average {figures['load_average_before']} before, {figures['load_average_1min']} after, "
              f"on {figures['cpu_count']} CPUs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
