"""Regenerate the screenshots of the README and the docs in ``docs/screenshots/`` with the real window.

Run: ``python -m app.screenshots`` (starts a private Xvfb when there is no display); name some of
``backlit window veined front compare presentation probe graph_lab`` to write only those, ``--out FOLDER``
to write elsewhere, ``--help`` for the usage.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "docs" / "screenshots"
#: The screenshots this script makes, in the order it makes them.
NAMES = ("first_start", "backlit", "picked", "window", "veined", "front", "compare", "presentation", "probe",
         "graph_lab", "soft")
#: The temperatures of the "One path ↔ all paths" screenshots (slider positions of the soft model), and their files.
SOFT_TEMPERATURES = {0.0: "explorer_soft_t0.png", 0.32: "explorer_soft_t0_32.png", 3.2: "explorer_soft_t3_2.png"}
#: The window's size in every window screenshot: a 1280 x 720 laptop screen less a title bar.
WINDOW_SIZE = (1280, 680)


def _settle(app, seconds: float = 1.0) -> None:  # type: ignore[no-untyped-def]
    """Process events for a while: the panels' plots redraw on timers."""
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        app.processEvents()


def _front_point(window) -> np.ndarray:  # type: ignore[no-untyped-def]
    """A vertex of the bunny's flank that faces the camera (its path runs through the body)."""
    result = window.state.result
    camera = np.asarray(window.plotter.camera.position)
    vertices = result.mesh.vertices
    facing = (camera - vertices) / np.linalg.norm(camera - vertices, axis=1, keepdims=True)
    normals = result.mesh.vertex_normals()
    score = np.einsum("ij,ij->i", normals, facing) - 0.02 * np.abs(vertices[:, 2] - 0.0) - 0.01 * np.abs(vertices[:, 0])
    return vertices[np.argmax(score)]


def soft_screenshots(window, app, out: Path, *, timeout_s: float = 900.0) -> list[Path]:  # type: ignore[no-untyped-def]
    """The back-lit marble bunny at three positions of "One path ↔ all paths", then a picked voxel's path density."""
    import time

    from app.state import default_settings
    from app.state.path_density import temperature_position

    panel = window.scene_panel
    window.state.pick_point(None)
    window.view_panel.show_slices.setChecked(False)
    window.state.view.surface_opacity = 1.0
    window.state.view.show_light_widget = False
    window.state.settings = default_settings(window.state.settings.resolution)
    window.side_panel.show_section("scene")
    written = []
    maximum = panel._max_temperature
    for temperature, name in SOFT_TEMPERATURES.items():
        panel.temperature.setValue(temperature_position(temperature, maximum))
        window.wait_for_result(120)
        _settle(app)
        window.statusBar().clearMessage()
        window.grab().save(str(out / name))
        written.append(out / name)
    # The path density of a voxel on the flank facing the camera, at T = 0.32: the paths that bring it its light.
    panel.temperature.setValue(temperature_position(0.32, maximum))
    window.wait_for_result(120)
    window.state.pick_point(_front_point(window))
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not (window.density_bridge.idle and window.state.path_density is not None):
        app.processEvents()
        time.sleep(0.02)
    _settle(app)
    window.statusBar().clearMessage()
    window.grab().save(str(out / "explorer_path_density.png"))
    written.append(out / "explorer_path_density.png")
    return written


def front_screenshot(window, app, out: Path) -> Path:  # type: ignore[no-untyped-def]
    """The shortest-path front in the marble bunny lit from the left: D on the slices where it has arrived."""
    from app.state import direction_from_angles

    window.state.pick_point(None)
    window.state.view.show_light_widget = True
    window.state.update_settings(material="marble")
    window.state.update_light(direction=direction_from_angles(170.0, 20.0))
    window.state.view.slice_field = "optical_depth"
    window.state.view.slice_channel = 0
    window.view_panel.show_slices.setChecked(True)
    window.state.view.slice_position = (0.5, 0.62, 0.45)
    window.wait_for_result(60)
    window.front_panel.show_front.setChecked(True)
    window.state.front.depth = round(0.3 * window.state.front_limit(), 2)
    for _ in range(20):
        app.processEvents()
    path = out / "explorer_front.png"
    window.statusBar().clearMessage()  # not the last save's note
    window.grab().save(str(path))
    window.front_panel.show_front.setChecked(False)
    return path


def compare_screenshot(window, app, out: Path) -> Path:  # type: ignore[no-untyped-def]
    """The Comparison dock and the side-by-side view: tetrahedral diffusion against the shortest paths."""
    from qtpy import QtCore

    from app.state import direction_from_angles

    window.state.pick_point(None)
    window.view_panel.show_slices.setChecked(False)
    window.state.view.surface_opacity = 1.0
    window.state.view.show_light_widget = False
    window.state.update_settings(material="marble")
    window.state.update_light(direction=direction_from_angles(160.0, 30.0))
    window.wait_for_result(60)
    window.side_panel.show_section("compare")
    comparison = window.state.comparison
    comparison.refresh_available()
    comparison.settings.reference = "tet-diffusion"
    comparison.settings.methods = ("dijkstra",)
    if not comparison.request_run(window.state.result):
        raise RuntimeError(f"The comparison did not start: {comparison.note}")
    deadline = QtCore.QDeadlineTimer(600_000)
    while comparison.running and not deadline.hasExpired():
        app.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 50)
    if comparison.comparison is None:
        raise RuntimeError(f"The comparison failed: {comparison.note}")
    window.comparison_panel.difference.setChecked(True)
    # The side-by-side view is a tab of the central area, shown when the comparison arrives.
    window.views.setCurrentWidget(window.compare_plotter.interactor)
    for _ in range(30):
        app.processEvents()
    window.compare_renderer.reset_camera()
    window.compare_plotter.render()
    path = out / "explorer_compare.png"
    window.statusBar().clearMessage()  # not the last save's note
    window.grab().save(str(path))
    window.views.setCurrentIndex(0)
    return path


def presentation_screenshot(window, app, out: Path) -> Path:  # type: ignore[no-untyped-def]
    """A scene preset in presentation mode, the window at 1280 x 720 (a projector's screen)."""
    window.state.pick_point(None)
    window.teaching.apply_preset("thin-thick")
    window.wait_for_result(120)
    size = window.size()
    window.resize(1280, 720)  # the whole screen, as presentation mode takes it
    window.teaching.presentation.enter(full_screen=False)  # the size of a 1280 x 720 screen, whatever this one is
    window.state.view.show_light_widget = False
    for _ in range(30):
        app.processEvents()
    path = out / "presentation_thin_thick.png"
    window.grab().save(str(path))
    window.teaching.presentation.leave()
    window.resize(size)
    window.state.view.show_light_widget = True
    return path


def probe_screenshot(window, app, out: Path) -> Path:  # type: ignore[no-untyped-def]
    """The line probe across the bunny lit from the side: D, radiance and κ per channel along the line."""
    from app.state import direction_from_angles

    window.teaching.apply_preset("material-skin")
    window.wait_for_result(120)
    window.state.update_light(direction=direction_from_angles(160.0, 30.0))
    window.wait_for_result(60)
    window.side_panel.show_section("probe")
    result = window.state.result
    lower, upper = result.mesh.bounds
    centre = (lower + upper) / 2
    # Left (the lit side) to right through the body, a little below the middle.
    start = np.array([lower[0] - 2.0, centre[1], centre[2] - 0.1 * (upper[2] - lower[2])])
    end = np.array([upper[0] + 2.0, centre[1], start[2]])
    window.state.probe.set_line(start, end, result)
    for _ in range(30):
        app.processEvents()
    window.probe_panel._draw()
    for _ in range(10):
        app.processEvents()
    path = out / "explorer_probe.png"
    window.statusBar().clearMessage()
    window.grab().save(str(path))
    window.state.probe.clear()
    return path


def graph_lab_screenshot(window, app, out: Path) -> Path:  # type: ignore[no-untyped-def]
    """The Graph lab mid-way on the paper graph: round 3 beside Dijkstra's step 3, the path to E picked."""
    lab_window = window.open_graph_lab()
    lab_window.resize(1100, 680)
    lab = lab_window.lab
    lab.use_paper()
    lab.set_step(3)
    lab.pick(lab.graph.node_named("E"))
    for _ in range(20):
        app.processEvents()
    lab_window.canvas.draw()
    path = out / "graph_lab.png"
    lab_window.grab().save(str(path))
    lab_window.close()
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app.screenshots",
        description="Regenerate the screenshots of the README and the docs with the real window (a private Xvfb where there is no "
                    "display).",
    )
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"write only these screenshots: {', '.join(NAMES)} (default: all)")
    parser.add_argument("--out", type=Path, default=OUT, help=f"the folder to write them to (default: {OUT})")
    return parser


def cli(argv: list[str] | None = None) -> int:
    """``python -m app.screenshots [NAME ...] [--out FOLDER]``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    unknown = [name for name in args.names if name not in NAMES]
    if unknown:
        parser.error(f"there is no screenshot named '{unknown[0]}'; choose from {', '.join(NAMES)}")
    return main(args.out, tuple(args.names))


def main(out: Path = OUT, names: tuple[str, ...] = ()) -> int:
    """Write every screenshot, or only those named (see :data:`NAMES`)."""
    from app.display import Xvfb, has_display

    if not has_display():
        Xvfb(1280, 720, end_with_last_client=True).start()  # a laptop's screen
    from qtpy import QtWidgets

    from app.main_window import MainWindow
    from app.state import default_settings, direction_from_angles

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    out.mkdir(parents=True, exist_ok=True)
    # A first start: preferences of its own, so the first-start hint shows whatever this machine remembers.
    import os
    import tempfile

    os.environ["SSS_CONFIG_DIR"] = tempfile.mkdtemp(prefix="sss-screenshots-")
    window = MainWindow(default_settings(64))
    window.resize(*WINDOW_SIZE)
    window.show()
    if not window.wait_for_result(300):
        raise RuntimeError("The default scene did not finish computing.")
    _settle(app)
    if not names or "first_start" in names:
        window.statusBar().clearMessage()
        window.grab().save(str(out / "explorer_first_start.png"))
    window.hint.dismiss()
    window.state.view.show_light_widget = False
    for _ in range(5):
        app.processEvents()
    if not names or "backlit" in names:
        window.export_screenshot(out / "bunny_backlit.png")
    window.state.view.show_light_widget = True
    # A right-click on the opaque surface: the path shows through it, and the Path section opens with its plot.
    window.state.pick_point(_front_point(window))
    window.wait_for_result(30)
    _settle(app)
    if not names or "picked" in names:
        window.statusBar().clearMessage()
        window.grab().save(str(out / "explorer_picked_path.png"))
    window.state.view.slice_field = "optical_depth"
    window.view_panel.show_slices.setChecked(True)
    window.state.view.slice_position = (0.5, 0.62, 0.45)
    window.wait_for_result(30)
    for _ in range(20):
        app.processEvents()
    window.path_panel._draw_plot()
    window.shadow_view._draw()
    for _ in range(20):
        app.processEvents()
    if not names or "window" in names:
        window.statusBar().clearMessage()  # not the last save's note
        window.grab().save(str(out / "explorer_window.png"))
    # A heterogeneous material: veins of ketchup through marble, lit from the side.
    window.state.pick_point(None)
    window.view_panel.show_slices.setChecked(False)
    window.state.view.surface_opacity = 1.0
    window.state.view.show_light_widget = False
    window.state.update_settings(material="veined:marble+ketchup")
    window.state.update_light(direction=direction_from_angles(160.0, 30.0))
    window.wait_for_result(60)
    for _ in range(5):
        app.processEvents()
    if not names or "veined" in names:
        window.export_screenshot(out / "bunny_veined.png")
    if not names or "front" in names:
        front_screenshot(window, app, out)
    if not names or "compare" in names:
        compare_screenshot(window, app, out)
    if not names or "presentation" in names:
        presentation_screenshot(window, app, out)
    if not names or "probe" in names:
        probe_screenshot(window, app, out)
    if not names or "graph_lab" in names:
        graph_lab_screenshot(window, app, out)
    if not names or "soft" in names:
        soft_screenshots(window, app, out)
    window.close()
    print(f"wrote screenshots to {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(cli())
