"""The window fits a 1280 x 720 screen view first: the 3D view has most of it, and every section of the side panel
shows whole, before and after a comparison."""

from __future__ import annotations

import pytest
from qtpy import QtWidgets

from sss_core import plugins
from sss_core.plugins import MethodEstimate

from .conftest import needs_window

pytestmark = needs_window

#: A 1280 x 720 screen less a title bar.
SCREEN = (1280, 680)


class HalfMethod:
    """Half the shortest-path radiance: a comparison that runs in no time."""

    name = "half"
    label = "Half the shortest-path radiance"

    def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
        return MethodEstimate(vertex_radiance=0.5 * scene.vertex_radiance)


def process(qtbot) -> None:  # type: ignore[no-untyped-def]
    for _ in range(5):
        QtWidgets.QApplication.processEvents()
    qtbot.wait(1)


def assert_fits(win) -> None:  # type: ignore[no-untyped-def]
    for size in (win.minimumSizeHint(), win.minimumSize()):
        assert size.width() <= SCREEN[0] and size.height() <= SCREEN[1], f"the window needs {size}, more than {SCREEN}"


def assert_view_first_and_every_section_fits(win, qtbot) -> None:  # type: ignore[no-untyped-def]
    """At 1280 x 680, the 3D view has at least 55 % of the window, and every section shows whole, unscrolled."""
    win.resize(*SCREEN)
    process(qtbot)
    assert win.height() <= SCREEN[1] and win.width() <= SCREEN[0]
    view = win.views
    share = view.width() * view.height() / (win.width() * win.height())
    assert share >= 0.55, f"the view has {share:.0%} of the window"
    panel = win.side_panel
    for key in panel.keys():
        panel.show_section(key)
        process(qtbot)
        area = panel.section(key)
        content = area.widget()
        assert not content.visibleRegion().isEmpty(), f"'{key}' is not on screen when opened"
        # Nothing cut off and nothing to scroll: the section's controls fit its height as they are.
        assert area.verticalScrollBar().maximum() == 0, f"'{key}' scrolls by {area.verticalScrollBar().maximum()} px"
        assert content.height() >= content.minimumSizeHint().height(), key
        assert win.rect().contains(win.side_dock.geometry())
    bar = win.statusBar()
    assert bar.isVisible() and bar.geometry().bottom() <= win.height() and bar.height() > 0


def test_the_view_comes_first_and_every_section_fits_a_laptop_screen_before_and_after_a_comparison(
        window, qtbot, monkeypatch):
    assert_fits(window)
    assert_view_first_and_every_section_fits(window, qtbot)

    monkeypatch.setattr(plugins, "_registered", dict(plugins._registered))
    monkeypatch.setattr(plugins, "_instances", dict(plugins._instances))
    plugins.register_method("half", HalfMethod)
    comparison = window.state.comparison
    comparison.refresh_available()
    comparison.settings.reference = "dijkstra"
    comparison.settings.methods = ("half",)
    assert comparison.request_run(window.state.result)
    qtbot.waitUntil(lambda: not comparison.running, timeout=60000)
    assert comparison.comparison is not None, comparison.note
    process(qtbot)
    # The side-by-side view is a tab of the central area, and the Compare section opens with the result.
    assert window.views.currentWidget() is window.compare_plotter.interactor
    assert window.side_panel.current() == "compare"
    assert window.compare_plotter.interactor.height() >= 200
    assert_fits(window)
    assert_view_first_and_every_section_fits(window, qtbot)
    window.views.setCurrentIndex(0)
    process(qtbot)
    assert window.plotter.interactor.isVisible()


def test_a_long_status_line_does_not_widen_the_window(window, qtbot):
    window.state.status_changed.emit("a very long status line " * 40)
    process(qtbot)
    assert window.minimumSizeHint().width() <= SCREEN[0]
    assert window.status.text().startswith("a very long status line")


def test_on_a_1080p_screen_at_150_percent_the_window_opens_within_it(tmp_path):
    """A fresh process on its own 1920 x 1080 X server at 150 % (1280 x 720 logical pixels): the window's first
    size fits the screen, docks and status bar included (the window used to open at 1400 x 900 whatever the
    screen)."""
    screen, scale = (1920, 1080), "1.5"
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from app.display import Xvfb

    if not Xvfb.available():
        pytest.skip("Xvfb is not installed")
    root = Path(__file__).resolve().parents[2]
    code = f"""
import json, sys
sys.path.insert(0, {str(root)!r})
from app.display import Xvfb
Xvfb({screen[0]}, {screen[1]}, end_with_last_client=True).start()
from dataclasses import replace
from qtpy import QtWidgets
app = QtWidgets.QApplication(sys.argv[:1])
from app.main_window import MainWindow
from app.state import default_settings
window = MainWindow(replace(default_settings(16), model="sphere", shadow_map_resolution=64))
window.show()
assert window.wait_for_result(120)
for _ in range(20):
    app.processEvents()
screen = window.screen().availableGeometry()
inside = window.rect()
print("FIT=" + json.dumps(dict(
    screen=[screen.width(), screen.height()], window=[window.width(), window.height()],
    docks_inside=all(inside.contains(dock.geometry()) and dock.height() > 60 for dock in window.docks()),
    view=[window.views.width(), window.views.height()],
    status_inside=inside.contains(window.statusBar().geometry()))))
window.close()
"""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    env["NUMBA_THREADING_LAYER"] = "omp"
    env["QT_SCALE_FACTOR"] = scale
    done = subprocess.run([sys.executable, "-I", "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    fit = json.loads([line for line in done.stdout.splitlines() if line.startswith("FIT=")][-1][4:])
    assert fit["screen"] == [1280, 720]
    assert fit["window"][0] <= 1280 and fit["window"][1] <= 720 - 40
    # The side panel is inside the window and the view has most of it.
    assert fit["docks_inside"] and fit["view"][0] * fit["view"][1] >= 0.55 * fit["window"][0] * fit["window"][1]
    assert fit["status_inside"]
