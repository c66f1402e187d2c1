"""The Graph lab window, opened from the View menu of the real window and driven with its buttons and the mouse."""

from __future__ import annotations

import pytest
from qtpy import QtCore

import app.state.graph_lab
from app.qt.graph_lab import GraphLabWindow
from app.state import AppState

from .conftest import needs_window

pytestmark = needs_window


def _menu_action(win, text):  # type: ignore[no-untyped-def]
    return next(a for a in win._view_menu.actions() if a.text().replace("&", "") == text)


def test_the_view_menu_opens_the_lab_and_its_buttons_step_back_and_reset(window, qtbot):
    _menu_action(window, "Graph lab…").trigger()
    lab_window = window.graph_lab
    assert lab_window is not None and lab_window.isVisible()
    qtbot.waitExposed(lab_window)
    lab = lab_window.lab
    for _ in range(3):
        qtbot.mouseClick(lab_window.step_button, QtCore.Qt.MouseButton.LeftButton)
    assert lab.step == 3 and lab_window.step_label.text() == "Step 3 of 6"
    assert lab.rounds_values().tolist()[2] == 5.0  # C, as in the hand-worked table's round 3
    assert lab_window.rounds_sentence.text().startswith("Round 3: the 3 nodes written in round 2 (D, E, F)")
    assert lab_window.dijkstra_sentence.text().startswith("Step 3: D holds the smallest value")
    assert lab_window.rounds_counts.text().startswith("Rounds: 9 of 11 writes")
    assert lab_window.dijkstra_counts.text().startswith("Dijkstra: 7 of 9 writes")
    qtbot.mouseClick(lab_window.back_button, QtCore.Qt.MouseButton.LeftButton)
    assert lab.step == 2 and lab_window.rounds_sentence.text().startswith("Round 2:")
    qtbot.mouseClick(lab_window.reset_button, QtCore.Qt.MouseButton.LeftButton)
    assert lab.step == 0 and not lab_window.back_button.isEnabled()
    assert window.open_graph_lab() is lab_window  # made once


def test_play_runs_to_the_end_and_a_click_on_a_node_shows_its_path(window, qtbot, monkeypatch):
    monkeypatch.setitem(app.state.graph_lab.PLAY_MS, "paper", 20)
    lab_window = window.open_graph_lab()
    lab = lab_window.lab
    qtbot.mouseClick(lab_window.play_button, QtCore.Qt.MouseButton.LeftButton)
    assert lab.playing and lab_window.play_button.text() == "Pause"
    qtbot.waitUntil(lambda: lab.finished and not lab.playing, timeout=10_000)
    assert lab_window.play_button.text() == "Play" and not lab_window.step_button.isEnabled()
    # Click on F in the left panel: map its drawing position to the canvas' pixels (matplotlib's y runs upwards).
    lab_window.canvas.draw()
    x, y = lab_window.rounds_axes.transData.transform(lab.graph.positions[lab.graph.node_named("F")])
    ratio = lab_window.canvas.device_pixel_ratio
    point = QtCore.QPoint(int(x / ratio), int(lab_window.canvas.height() - y / ratio))
    qtbot.mouseClick(lab_window.canvas, QtCore.Qt.MouseButton.LeftButton, pos=point)
    qtbot.waitUntil(lambda: lab.picked == lab.graph.node_named("F"), timeout=5_000)
    assert lab_window.path_label.text() == "Path to F: A → B → D → C → E → F, value 7."
    lab_window.play_button.click()
    assert lab.playing and lab.step == 0  # Play at the end starts again
    lab_window.close()
    assert not lab.playing and not lab_window.timer.isActive()


def test_the_lab_takes_a_slice_of_the_scene_and_keeps_it_when_a_layer_is_refused(window, qtbot):
    lab_window = window.open_graph_lab()
    lab = lab_window.lab
    lab_window.source.setCurrentIndex(1)
    lab_window.source.activated.emit(1)
    graph = lab.graph
    assert graph.kind == "slice" and lab_window.title.text().startswith(f"Layer {graph.slice.index} across z")
    assert graph.slice.grid_shape == window.state.result.grid.shape
    qtbot.mouseClick(lab_window.step_button, QtCore.Qt.MouseButton.LeftButton)
    lab_window.index.setValue(0)  # the empty padding layer
    lab_window.index.editingFinished.emit()
    assert "Layer 0 across z has no object voxel" in lab_window.note.text()
    assert lab.graph is graph and lab.step == 1 and lab_window.source.currentIndex() == 1
    lab_window.source.setCurrentIndex(0)
    lab_window.source.activated.emit(0)
    assert lab.graph.kind == "paper" and lab_window.note.text() == ""


def test_without_a_result_the_slice_is_refused_in_one_sentence(qtbot):
    lab_window = GraphLabWindow(AppState())
    qtbot.addWidget(lab_window)
    lab_window.source.setCurrentIndex(1)
    lab_window.source.activated.emit(1)
    assert lab_window.note.text().startswith("No scene has been computed yet")
    assert lab_window.lab.graph.kind == "paper" and lab_window.source.currentIndex() == 0


@pytest.mark.parametrize("steps", [0, 4])
def test_the_panels_draw_the_values_so_far(steps, qtbot):
    lab_window = GraphLabWindow(AppState())
    qtbot.addWidget(lab_window)
    lab_window.lab.set_step(steps)
    texts = {t.get_text() for t in lab_window.rounds_axes.texts}
    expected = {"0", "∞"} if steps == 0 else {"0", "2", "5", "3", "6", "8"}
    assert expected <= texts
