"""Benchmark: how many new images per second the real window shows while an animation plays.

Opens the explorer's main window (under a private Xvfb when there is no
display) on a model, picks an animation source in the Animation panel (a
deformer on the model, or the blobs), plays it for a warm-up (numba compiles
per array layout) and then for ``--seconds`` seconds, and prints the frames
shown per second, the panel's own figure (images put on screen per second, from
the render layer's frame clock), the mean full-recompute time per frame and
the mean draw time on the GUI thread (prepare, render, compose), and how many
of the frames that fell due were skipped because they could not be computed in
time.

Run: ``python -m app.bench_animation --model bunny --source twist --resolutions 32,64``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import replace
from typing import Any


def _play_for(window: Any, seconds: float) -> None:
    from qtpy import QtCore, QtWidgets

    app = QtWidgets.QApplication.instance()
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        app.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 10)


def run(resolution: int, seconds: float, *, model: str = "bunny", source: str = "twist",
        window_size: tuple[int, int] = (1280, 800), warm_up_s: float = 3.0) -> dict[str, Any]:
    """Play ``source`` on ``model`` at ``resolution`` in a shown window and return the figures."""
    from qtpy import QtWidgets

    from app.main_window import MainWindow
    from app.state import default_settings

    QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = MainWindow(replace(default_settings(resolution), model=model))
    window.resize(*window_size)
    window.show()
    window.wait_for_result(300)
    animation, player, clock = window.animation, window.animation_player, window.renderer.clock
    animation.choose_source(source)
    shown: list[Any] = []
    animation.frame_changed.connect(lambda frame: shown.append((frame, window.state.result)) if frame else None)
    animation.settings.playing = True
    _play_for(window, warm_up_s)
    frames_before, images_before, requests_before = player.frames_played, clock.frames, player.requests
    shown.clear()
    rates = []
    animation.rate_changed.connect(lambda rate: rates.append(rate) if rate > 0 else None)
    start = time.perf_counter()
    _play_for(window, seconds)
    elapsed = time.perf_counter() - start
    animation.settings.playing = False
    window.wait_for_result(120)
    frames = player.frames_played - frames_before
    images = [image for image in clock.images if image.shown_at >= start][: clock.frames - images_before]
    fps = animation.settings.fps
    due = int(elapsed * fps)
    computed = [result.timings_ms.get("total", 0.0) for _, result in shown]
    components = sorted({frame.components for frame, _ in shown})

    def mean(values: list[float]) -> float:
        return round(statistics.fmean(values), 1) if values else 0.0

    figures = {
        "model": model if source != "blobs" else "blobs",
        "source": source,
        "resolution": resolution,
        "seconds": round(elapsed, 2),
        "frames_shown": frames,
        "frames_per_second": round(frames / elapsed, 1),
        "panel_frames_per_second": round(statistics.median(rates), 1) if rates else 0.0,
        "frames_due": due,
        "frames_skipped": max(due - frames, 0),
        "requests": player.requests - requests_before,
        "mean_compute_ms": mean(computed),
        "draw_ms": {
            "prepare": mean([i.prepare_ms for i in images]),
            "render": mean([i.render_ms for i in images]),
            "compose": mean([i.compose_ms for i in images]),
            "total": mean([i.draw_ms for i in images]),
        },
        "components": components,
        "grid": list(shown[-1][1].grid.shape) if shown else None,
        "vertices": len(shown[-1][1].mesh.vertices) if shown else None,
    }
    window.close()
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.bench_animation", description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", default="32,64", help="comma-separated (default 32,64)")
    parser.add_argument("--model", default="bunny", help="the model a deformer moves (default bunny)")
    parser.add_argument("--source", default="twist", help="twist, bend, squash, wave or blobs (default twist)")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON only")
    args = parser.parse_args(argv)
    from app.display import Xvfb, has_display

    if not has_display():
        Xvfb(end_with_last_client=True).start()  # ends by itself when Qt disconnects at exit
    for resolution in (int(r) for r in args.resolutions.split(",")):
        figures = run(resolution, args.seconds, model=args.model, source=args.source)
        if args.json:
            print(json.dumps(figures))
            continue
        draw = figures["draw_ms"]
        print(f"{figures['model']} {args.source if args.source != 'blobs' else ''} at resolution {resolution}: "
              f"{figures['frames_per_second']} frames/s shown (panel: {figures['panel_frames_per_second']}); "
              f"{figures['frames_shown']} frames in {figures['seconds']} s, {figures['frames_skipped']} of "
              f"{figures['frames_due']} due skipped; compute {figures['mean_compute_ms']} ms a frame, draw "
              f"{draw['total']} ms (prepare {draw['prepare']}, render {draw['render']}, compose {draw['compose']}); "
              f"grid {figures['grid']}, {figures['vertices']} vertices, components {figures['components']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
