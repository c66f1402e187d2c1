"""The Graph lab's state without Qt: stepping, Play, picking, and a slice that cannot be made."""

from __future__ import annotations

import math

import pytest

import app.state.graph_lab
from app.state.graph_lab import GraphLabState, SliceChoice
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings

INF = math.inf


@pytest.fixture(scope="module")
def sphere_result():  # type: ignore[no-untyped-def]
    return Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=64))


def test_one_counter_steps_both_searches_and_stops_at_the_end():
    lab = GraphLabState()
    seen = []
    lab.changed.connect(lambda: seen.append(lab.step))
    assert lab.step == 0 and lab.last_step == 6  # 7 rounds (0-6) and 7 Dijkstra steps
    assert lab.rounds_values().tolist() == [0.0, INF, INF, INF, INF, INF]
    for _ in range(3):
        assert lab.step_forward()
    assert lab.rounds_values().tolist() == [0.0, 2.0, 5.0, 3.0, 7.0, 8.0]
    assert lab.dijkstra_values().tolist() == [0.0, 2.0, 5.0, 3.0, 8.0, INF]
    assert [lab.graph.names[n] for n in lab.rounds_step().written] == ["C", "F"]
    assert [lab.graph.names[n] for n in lab.settled().nonzero()[0]] == ["A", "B", "D"]
    assert lab.writes_so_far() == (9, 7)
    assert lab.step_text() == "Step 3 of 6"
    lab.step_back()
    assert lab.step == 2 and lab.rounds_values().tolist() == [0.0, 2.0, 6.0, 3.0, 7.0, 10.0]
    while lab.step_forward():
        pass
    assert lab.finished and lab.step == 6 and not lab.step_forward()
    assert lab.writes_so_far() == (11, 9)
    lab.reset()
    assert lab.step == 0
    assert seen == [1, 2, 3, 2, 3, 4, 5, 6, 0]


def test_play_stops_at_the_end_and_starts_again_from_the_first_step():
    lab = GraphLabState()
    states = []
    lab.playing_changed.connect(states.append)
    lab.playing = True
    while lab.playing:  # what the window's timer does
        lab.step_forward()
    assert lab.finished and states == [True, False]
    lab.playing = True
    assert lab.step == 0 and lab.playing
    lab.step_back()  # any manual step stops Play
    assert not lab.playing


def test_a_picked_node_shows_its_final_path():
    lab = GraphLabState()
    assert lab.path_text() == "Path to E: A → B → D → C → E, value 6."  # the lesson's node, from the start
    lab.pick_near(3.3, -0.1)  # beside F
    assert lab.graph.names[lab.picked] == "F" and lab.path_text().endswith("C → E → F, value 7.")
    lab.pick(None)
    assert lab.path() == [] and lab.path_text().startswith("Click a node")


def test_a_slice_of_the_scene_and_a_slice_that_cannot_be_made(sphere_result):
    lab = GraphLabState()
    errors = []
    lab.error.connect(errors.append)
    assert lab.use_slice(sphere_result, SliceChoice(axis="x"))
    graph = lab.graph
    assert graph.kind == "slice" and graph.slice.axis == 0 and lab.title().startswith(f"Layer {graph.slice.index}")
    lab.step_forward()
    assert not lab.use_slice(sphere_result, SliceChoice(axis="x", index=0))
    assert lab.graph is graph and lab.step == 1  # the last good state stays
    assert errors == [lab.note] and "Layer 0 across x has no object voxel" in lab.note
    assert not lab.use_slice(None)
    assert "No scene has been computed yet" in lab.note and lab.graph is graph
    lab.pick_near(float(graph.positions[5, 1]), float(graph.positions[5, 0]))  # drawn as (column, row)
    assert lab.picked == 5 and lab.path()[-1] == 5
    lab.use_paper()
    assert lab.graph.kind == "paper" and lab.note == ""


def test_a_slice_too_large_to_step_through_is_refused(sphere_result, monkeypatch):
    lab = GraphLabState()
    monkeypatch.setattr(app.state.graph_lab, "MAX_LAB_VOXELS", 20)
    assert not lab.use_slice(sphere_result, SliceChoice(axis="z"))
    assert "voxels and the lab steps through at most 20; lower the resolution" in lab.note
    assert lab.graph.kind == "paper"
