"""A recompute in the window: its stages and progress in the status bar, Cancel and Esc, refusals.

The computations are real (the pipeline on a small sphere). Where a test must act while a computation is under
way, the pipeline's mesh loader holds a ``held-`` model until the test lets it go, so nothing depends on timing.
"""

from __future__ import annotations

import threading
from dataclasses import replace

import pytest
import pyvista as pv
from qtpy import QtCore

from app.qt.status import STAGE_WORDS
from sss_core.backends.memory import available_memory_bytes
from sss_core.geometry.models import load_model
from sss_core.pipeline import STAGES, Pipeline

from .conftest import needs_window, open_window, settle

pytestmark = needs_window


class HeldLoader:
    """Loads models as usual; ``held-NAME`` loads NAME once the test opens the gate; ``oom-NAME`` runs out of memory."""

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.waiting = threading.Event()

    def __call__(self, name: str):  # type: ignore[no-untyped-def]
        if name.startswith("oom-"):
            raise MemoryError  # what numpy raises when an allocation fails
        if name.startswith("held-"):
            self.waiting.set()
            assert self.gate.wait(60), "the test never let the held model go"
            name = name.removeprefix("held-")
        return load_model(name)


@pytest.fixture
def held():  # type: ignore[no-untyped-def]
    loader = HeldLoader()
    yield loader
    loader.gate.set()  # never leave the worker waiting


@pytest.fixture
def held_window(qtbot, small_settings, held):  # type: ignore[no-untyped-def]
    yield from open_window(qtbot, small_settings, pipeline=Pipeline(mesh_loader=held))


def test_a_recompute_shows_each_stage_and_its_progress_in_the_status_bar(window):
    seen = []

    def record(stage, index, total):  # type: ignore[no-untyped-def]
        # Connected after the window's own slot: what the person sees at this stage.
        seen.append((stage, index, total, window.status.text(), window.progress.isVisible(),
                     window.progress.bar.value(), window.progress.cancel.isEnabled()))

    window.bridge.stage_started.connect(record)
    window.scene_panel.resolution.setValue(16)
    settle(window)
    result = window.state.result
    assert result.grid.shape == (18, 18, 18)
    # Every stage that ran was announced, in the pipeline's order, and no other.
    assert [row[0] for row in seen] == list(result.recomputed) and "grid" in result.recomputed
    for stage, index, total, text, visible, value, cancellable in seen:
        assert index == STAGES.index(stage) and total == len(STAGES)
        assert STAGE_WORDS[stage] in text and f"stage {index + 1} of {total}" in text and "Esc" in text
        assert visible and value == index and cancellable
    # Done: the bar is gone and the status line describes the new result, not a stage.
    assert not window.progress.isVisible()
    assert "Computing" not in window.status.text() and "new scene" in window.status.text()
    assert "paths (solve)" in window.status.toolTip()


def test_cancel_stops_the_recompute_and_keeps_the_result_on_screen(held_window, held, qtbot):
    win = held_window
    before = win.state.result
    win.state.update_settings(model="held-box")
    qtbot.waitUntil(lambda: held.waiting.is_set() and win.progress.isVisible(), timeout=30000)
    assert STAGE_WORDS["mesh"] in win.status.text()
    qtbot.mouseClick(win.progress.cancel, QtCore.Qt.MouseButton.LeftButton)
    # At once: back to the settings of the result on screen, and the panels show them.
    assert win.state.settings == before.settings and win.scene_panel.model.currentText() == "sphere"
    assert "Cancelling" in win.status.text() and not win.progress.cancel.isEnabled()
    held.gate.set()  # the mesh stage ends; the worker stops before the grid
    qtbot.waitUntil(lambda: not win.bridge.cancelling, timeout=30000)
    assert win.bridge.engine.wait_idle(30)
    qtbot.wait(50)  # let anything the worker sent arrive
    assert win.state.result is before and win.bridge.engine.cancelled == 1
    assert win.status.text() == "Cancelled; the result on screen stays." and not win.progress.isVisible()
    assert win.last_error is None
    # The window goes on working, on the kept scene.
    win.scene_panel.resolution.setValue(20)
    settle(win)
    assert win.state.result.grid.shape == (22, 22, 22) and win.state.result.settings.model == "sphere"


def test_esc_cancels_a_recompute_and_does_nothing_when_idle(held_window, held, qtbot):
    win = held_window
    before = win.state.result
    win.activateWindow()
    qtbot.waitActive(win)  # the window's shortcuts work while it is the active window
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Escape)
    assert win.status.text() != "Cancelled; the result on screen stays." and not win.cancel_recompute()
    win.state.update_settings(model="held-torus", resolution=16)
    qtbot.waitUntil(lambda: held.waiting.is_set() and win.progress.isVisible(), timeout=30000)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Escape)
    assert win.state.settings == before.settings and win.scene_panel.resolution.value() == 24
    held.gate.set()
    qtbot.waitUntil(lambda: not win.bridge.cancelling, timeout=30000)
    assert win.bridge.engine.wait_idle(30)
    qtbot.wait(50)
    assert win.state.result is before and "Cancelled" in win.status.text()


def plates(path):  # type: ignore[no-untyped-def]
    """Two 2 mm plates 46 mm apart: a grid of 8 voxels along 50 mm has no voxel centre inside either."""
    top = pv.Box(bounds=(0, 50, 0, 50, 48, 50)).triangulate()
    pv.Box(bounds=(0, 50, 0, 50, 0, 2)).triangulate().merge(top).save(path)
    return path


def test_a_resolution_the_core_refuses_gives_a_message_and_keeps_the_last_good_state(window, tmp_path):
    window.open_mesh(plates(tmp_path / "plates.stl"))
    settle(window)
    good = window.state.result
    assert good.settings.model.endswith("plates.stl") and window.last_error is None
    window.scene_panel.resolution.setValue(8)
    settle(window)
    message = window.last_error
    assert message is not None and "No voxel centre of 'plates'" in message and "resolution 8" in message
    assert "\n" not in message and "Traceback" not in message and window.error_box.isVisible()
    # The last good state: its result, its settings and the control that asked for the refused value.
    assert window.state.result is good and window.state.settings == good.settings
    assert window.scene_panel.resolution.value() == 24
    assert not window.progress.isVisible() and "Computing" not in window.status.text()


@pytest.mark.parametrize("case", ["missing", "corrupt", "folder"])
def test_a_mesh_that_cannot_be_opened_at_start_up_opens_the_default_scene_with_a_message(
        qtbot, small_settings, tmp_path, case):
    path = {"missing": tmp_path / "missing.ply", "corrupt": tmp_path / "corrupt.ply", "folder": tmp_path}[case]
    if case == "corrupt":
        path.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")
    fallback = replace(small_settings, model="box")
    win = next(open_window(qtbot, replace(small_settings, model=str(path)), fallback=fallback))
    try:
        assert win.state.result.settings == fallback and win.scene_panel.model.currentText() == "box"
        message = win.last_error
        assert message is not None and str(path.name) in message and "default scene" in message
        assert message.endswith(".") and "\n" not in message and "Traceback" not in message
        assert win.error_box.isVisible() and win.error_box.text() == message
        assert win.status.text().startswith("Ready · new scene") and "(solve)" in win.status.toolTip()
    finally:
        win.close()


def test_the_command_line_window_falls_back_to_the_default_scene(qtbot, tmp_path):
    from app.__main__ import build_parser, build_window

    args = build_parser().parse_args([str(tmp_path / "missing.ply"), "--resolution", "12"])
    win = build_window(args)
    qtbot.addWidget(win)
    win.show()
    try:
        assert win.wait_for_result(120)
        assert win.state.result.settings.model == "bunny" and win.state.result.settings.resolution == 12
        assert "missing.ply" in (win.last_error or "") and "does not exist" in win.last_error
    finally:
        win.close()


def test_running_out_of_memory_anyway_is_one_sentence_and_keeps_the_last_good_state(held_window):
    win = held_window
    before = win.state.result
    win.state.update_settings(model="oom-box")
    settle(win)
    # One sentence, the engine's or the core's own (which names the stage), never "failed unexpectedly".
    message = win.last_error
    assert message is not None and "memory" in message and "choose a lower resolution" in message
    assert "unexpectedly" not in message and "\n" not in message
    assert win.state.result is before and win.state.settings == before.settings


@pytest.mark.parametrize("module", ["app.qt.status", "app.pictures"])
def test_the_examples_in_these_modules_run(module):
    import doctest
    import importlib

    failures, tried = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert failures == 0 and tried > 0


def test_the_engine_cancels_before_the_next_stage_and_drops_a_waiting_request(held):
    from app.engine import Engine
    from sss_core.settings import SceneSettings

    results, cancelled, stages = [], [], []
    engine = Engine(lambda result, ticket: results.append(ticket), pipeline=Pipeline(mesh_loader=held),
                    on_stage=lambda stage, ticket: stages.append((stage, ticket)),
                    on_cancelled=cancelled.append)
    try:
        small = SceneSettings(model="held-sphere", resolution=12, shadow_map_resolution=32)
        first = engine.submit(small)
        assert held.waiting.wait(60)
        second = engine.submit(replace(small, model="box"))  # waits behind the held one
        engine.cancel()
        assert cancelled == [second]  # the waiting one is dropped at once
        held.gate.set()
        assert engine.wait_idle(60)
        # The running one stopped after its mesh stage: no other stage was announced, nothing was shown.
        assert cancelled == [second, first] and results == [] and stages == [("mesh", first)]
        assert engine.cancelled == 1 and engine.abandoned == 0
        # The finished mesh stage stays cached: asking again resumes after it.
        third = engine.submit(small)
        assert engine.wait_idle(60)
        assert results == [third] and [stage for stage, ticket in stages if ticket == third][0] == "grid"
    finally:
        held.gate.set()
        engine.close()


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"shadow_map_pixels_per_voxel": float("nan")}, "shadow_map_pixels_per_voxel"),
        ({"material": "layered:jelly"}, "Unknown material preset 'jelly'"),
        ({"material": "layered:"}, "needs two presets"),
    ],
    ids=["nan-map-density", "unknown-preset", "empty-mix"],
)
def test_settings_the_scene_refuses_give_a_message_and_change_nothing(window, change, says):
    before_settings, before = window.state.settings, window.state.result
    tickets = window.bridge._latest
    window.state.update_settings(**change)
    assert says in window.last_error and "\n" not in window.last_error
    assert window.state.settings is before_settings and window.bridge._latest == tickets  # nothing was asked for
    settle(window)
    assert window.state.result is before


def test_a_resolution_that_will_not_fit_in_memory_is_refused_with_an_estimate(window):
    """The core's memory check, under a limit on this process's address space a little above what it uses."""
    import resource


    good = window.state.result
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/status") as status:
        used = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (used + 2 * 2**30, hard))
    try:
        assert available_memory_bytes() <= 2 * 2**30 + 2**28
        window.scene_panel.resolution.setValue(512)
        settle(window)
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    message = window.last_error
    assert message is not None and "Resolution 512 needs about" in message and "GB" in message
    assert window.state.result is good and window.scene_panel.resolution.value() == 24
