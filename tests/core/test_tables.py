"""The one CSV writer, the comparison table it writes, and ``sss compare --csv``."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import pytest

from sss_core import plugins
from sss_core.commands.cli import main
from sss_core.compare import compare
from sss_core.compare.suite_table import TABLE_COLUMNS, comparison_table
from sss_core.errors import SSSInputError
from sss_core.outputs.tables import format_csv, write_csv
from sss_core.pipeline import run_scene
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

from ..refusals import assert_one_sentence_refusal


class Halved:
    name, label = "half", "half the shortest-path radiance"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        return MethodEstimate(vertex_radiance=0.5 * scene.vertex_radiance)


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_numbers_round_trip_in_full_and_missing_ones_are_empty(tmp_path: Path) -> None:
    rows = [{"name": "a, with a comma", "x": 0.1 + 0.2, "y": float("nan")}, {"name": 'q"uote', "x": 1e-300, "y": 7}]
    path = write_csv(tmp_path / "t.csv", rows, ("name", "x", "y"))
    read = read_csv(path)
    assert [r["name"] for r in read] == ["a, with a comma", 'q"uote']
    assert [float(r["x"]) for r in read] == [0.1 + 0.2, 1e-300]
    assert [r["y"] for r in read] == ["", "7"]
    tabbed = format_csv(rows, ("name", "x"), delimiter="\t").splitlines()
    assert tabbed[0] == "name\tx" and tabbed[2] == '"q""uote"\t1e-300'


def test_a_table_file_must_be_csv(tmp_path: Path) -> None:
    with pytest.raises(SSSInputError, match="written as .csv") as refused:
        write_csv(tmp_path / "t.txt", [], ("a",))
    assert_one_sentence_refusal(str(refused.value), value="t.txt")  # one sentence: it was two
    with pytest.raises(SSSInputError, match="does not exist") as refused:
        write_csv(tmp_path / "missing" / "t.csv", [], ("a",))
    assert_one_sentence_refusal(str(refused.value), value="missing")


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return run_scene(SceneSettings(model="sphere", size_mm=20, resolution=12, shadow_map_resolution=64))


def test_the_comparison_table_has_a_row_per_method_with_its_metrics(scene: SceneResult) -> None:
    comparison = compare(scene, [Halved(), "dijkstra"], reference="half")
    rows = comparison_table(comparison)
    assert [r["method"] for r in rows] == ["half", "dijkstra"]
    assert rows[0]["note"] == "reference" and rows[1]["best_scale"] == pytest.approx(0.5)
    assert rows[1]["scene"] == "sphere, marble, resolution 12"


def test_sss_compare_writes_the_same_table_as_csv(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(plugins, "_registered", {"half": Halved})
    monkeypatch.setattr(plugins, "_instances", {})
    table = tmp_path / "table.csv"
    assert main(["compare", "--model", "sphere", "--size-mm", "20", "--resolution", "12", "--shadow-map", "64",
                 "--method", "half", "--csv", str(table)]) == 0
    assert f"wrote {table}" in capsys.readouterr().out
    read = read_csv(table)
    assert list(read[0]) == list(TABLE_COLUMNS)
    assert [r["method"] for r in read] == ["half", "dijkstra"]
    assert float(read[1]["best_scale"]) == pytest.approx(0.5)
    assert float(read[1]["relative_rmse"]) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("argv", "message"), [
    (["--csv", "table.txt"], "give a --csv path ending in .csv"),
    (["--csv", "missing/table.csv"], "does not exist"),
    (["--suite", "quick", "--out", "suite", "--csv", "t.csv"], "give --csv without --suite"),
])
def test_a_bad_csv_option_is_one_sentence(argv: list[str], message: str, tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["compare", "--model", "sphere", "--resolution", "12", "--method", "dijkstra", *argv]) == 2
    err = capsys.readouterr().err
    with_suite = "--suite" in argv  # then the refusal is of the pair, whatever the path
    assert message in assert_one_sentence_refusal(err, names=["--csv", "--suite"] if with_suite else "--csv",
                                                  value=None if with_suite else argv[argv.index("--csv") + 1])
