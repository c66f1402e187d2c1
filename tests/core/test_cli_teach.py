"""``sss teach``: the JSON the lab can be checked and scripted with, the table, and bad input in one sentence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sss_core.commands.cli import EXIT_BAD_INPUT, main

from ..refusals import assert_one_sentence_refusal

SPHERE = ["--model", "sphere", "--resolution", "12", "--shadow-map", "64"]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["teach", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_teach_paper_json_has_the_rounds_the_path_and_both_counts(capsys):
    code, out, err = _run(["--graph", "paper", "--json"], capsys)
    assert code == 0 and err == ""
    lesson = json.loads(out)
    assert lesson["path"] == ["A", "B", "D", "C", "E"] and lesson["path_value"] == 6.0
    assert lesson["nodes"] == ["A", "B", "C", "D", "E", "F"]
    assert lesson["rounds"][0] == [0.0, None, None, None, None, None]  # JSON has no inf
    assert lesson["rounds"][2] == [0.0, 2.0, 6.0, 3.0, 7.0, 10.0]
    assert lesson["rounds"][-1] == lesson["values"] == [0.0, 2.0, 5.0, 3.0, 6.0, 7.0]
    assert lesson["writes"] == {"rounds": 11, "dijkstra": 9}
    assert lesson["dijkstra"]["order"] == ["A", "B", "D", "C", "E", "F"] and lesson["dijkstra"]["steps"] == 6
    assert len(lesson["sentences"]) == len(lesson["rounds"])


def test_teach_paper_table_reads_round_by_round(capsys):
    code, out, _ = _run([], capsys)
    assert code == 0
    lines = out.splitlines()
    header = next(line for line in lines if line.startswith("round"))
    assert header.split() == ["round", "A", "B", "C", "D", "E", "F", "writes"]
    assert "    2     0    2    6    3    7   10       3" in lines
    assert "Shortest path to E: A → B → D → C → E (value 6)." in lines
    assert ("The rounds: 11 writes, 11 values sent on, 29 edges looked at. Dijkstra's order: 9 writes, 6 values sent "
            "on, 16 edges looked at.") in lines


def test_teach_slice_json_is_the_scenes_slice(capsys):
    code, out, err = _run(["--graph", "slice", *SPHERE, "--axis", "y", "--channel", "blue", "--json"], capsys)
    assert code == 0 and err == ""
    lesson = json.loads(out)
    where = lesson["slice"]
    assert where["axis"] == "y" and where["channel"] == "blue" and where["grid_shape"] == [14, 14, 14]
    assert all(voxel[1] == where["index"] for voxel in where["voxels"])
    assert lesson["rounds"][-1] == lesson["values"] and len(lesson["rounds"]) > 2
    final = np.array([np.inf if v is None else v for v in lesson["values"]])
    assert np.isfinite(final).all()  # the sphere's slice is connected
    path = lesson["path"]
    assert path[-1] == where["voxels"][int(np.argmax(final))]  # the voxel the light reaches last
    seeds = {tuple(where["voxels"][lesson["nodes"].index(name)]) for name in lesson["seeds"]}
    assert tuple(path[0]) in seeds
    assert lesson["path_voxels"][0] == int(np.ravel_multi_index(path[0], where["grid_shape"]))
    # Dijkstra sends on each value once; here, with 25 seeds round a disc of 88 voxels, it writes more than the rounds.
    assert lesson["expansions"]["dijkstra"] == len(lesson["nodes"]) < lesson["expansions"]["rounds"]
    assert lesson["relaxations"]["dijkstra"] < lesson["relaxations"]["rounds"]


def test_teach_slice_table_draws_the_slice(capsys):
    code, out, _ = _run(["--graph", "slice", *SPHERE], capsys)
    assert code == 0
    assert "across z of the scene's voxel graph (red κ" in out and "x down, y across" in out
    assert "Shortest path to (" in out


@pytest.mark.parametrize(
    ("argv", "names", "value", "message"),
    [
        (["--graph", "tree"], "--graph", "tree", "invalid choice: 'tree'"),
        (["--graph", "slice", "--axis", "w"], "--axis", "w", "invalid choice: 'w'"),
        (["--graph", "slice", *SPHERE, "--index", "99"], "--index", "99", "from 0 to 13 along z; got 99"),
        (["--graph", "slice", *SPHERE, "--index", "0"], "--index", "0", "layer 0 across z has no object voxel"),
        (["--graph", "slice", *SPHERE, "--light-dir", "1,0,0", "--axis", "x", "--index", "2"], "--index", "2",
         "layer 2 across x has no seed"),
        (["--graph", "slice", "--model", "teapot"], "model", "teapot", "Unknown model"),
        (["--graph", "paper", "--axis", "z"], ("--axis", "--graph slice"), None, "--axis chooses the slice of"),
        (["--index", "3", "--channel", "red"], ("--index", "--channel"), None, "--index and --channel choose the slice"),
        (["--model", "sphere"], ("--model", "--graph slice"), None, "the paper graph has none"),
        (["--resolution", "16", "--material", "skin1"], ("--resolution", "--material"), None, "choose the scene"),
    ],
)
def test_bad_input_is_one_sentence_and_exit_2(argv, names, value, message, capsys):
    code, out, err = _run(argv, capsys)
    assert code == EXIT_BAD_INPUT and out == ""
    assert message in assert_one_sentence_refusal(err, names=names, value=value), err
