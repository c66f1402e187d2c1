"""The accuracy suite: contrast in stops, the quick suite end to end, resuming, Ctrl-C, absent and failing methods.

Bad input covered (each one sentence, exit 2): an unknown suite, --suite without --out, an --out that is a
file, an --out whose parent is missing, --json with --suite, a scene option the suite fixes (--model,
--material, --light-dir), --reference other than path-traced, a --method the suite does not compare, --spp 0;
and in the library: contrast of a wrong shape, of nothing finite, a bad log floor, bad quantile weights.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sss_core import plugins
from sss_core.analysis.metrics import contrast_stops, weighted_quantile
from sss_core.commands.cli import main
from sss_core.compare import suite as suite_module
from sss_core.compare.suite import (
    SUITES,
    SuiteScene,
    run_suite,
    scene_light_direction,
)
from sss_core.compare.suite_table import TABLE_COLUMNS
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.geometry.models import load_sphere
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.warnings import SSSWarning

from ..refusals import assert_one_sentence_refusal

ONE_SCENE = dataclasses.replace(SUITES["quick"], scenes=SUITES["quick"].scenes[:1])
TWO_SCENES = SUITES["quick"]


def test_contrast_stops_on_known_numbers() -> None:
    grey = np.geomspace(1.0, 1024.0, 101)  # a stop every 10 samples: the 5th to the 95th sample span 9 stops
    assert contrast_stops(grey) == pytest.approx(9.0)
    assert contrast_stops(7.0 * grey) == pytest.approx(9.0)  # no dependence on scale
    rgb = np.stack([grey, grey, grey], axis=1)
    assert contrast_stops(rgb) == pytest.approx(9.0)
    # Only green counts much: luminance 0.7152 g + 0.2126 r + 0.0722 b.
    assert contrast_stops(np.stack([np.zeros(101), grey, np.zeros(101)], axis=1)) == pytest.approx(9.0)
    # Weights: all the weight on two samples, 2 and 8, gives 2 stops.
    weights = np.zeros(101)
    weights[[10, 30]] = 1.0
    assert contrast_stops(grey, weights=weights) == pytest.approx(2.0)
    assert contrast_stops(np.zeros((5, 3))) == 0.0  # black has no contrast
    # Black pixels count as floor x the brightest: 1e-4 is 13.3 stops below.
    half_black = np.concatenate([np.zeros(50), np.ones(50)])
    assert contrast_stops(half_black) == pytest.approx(np.log2(1e4))
    assert contrast_stops(half_black, floor=1e-2) == pytest.approx(np.log2(1e2))


@pytest.mark.parametrize(("call", "match"), [
    (lambda: contrast_stops(np.ones((4, 2))), "shape"),
    (lambda: contrast_stops(np.full(4, np.nan)), "no finite samples"),
    (lambda: contrast_stops(np.ones(4), floor=0.0), "log floor"),
    (lambda: contrast_stops(np.ones(4), weights=np.ones(3)), "weights must be 4"),
    (lambda: weighted_quantile(np.ones(3), 0.5, np.array([1.0, -1.0, 1.0])), "non-negative"),
    (lambda: weighted_quantile(np.ones(3), 1.5), "fraction from 0 to 1"),
    (lambda: weighted_quantile(np.ones(3), 0.5, np.zeros(3)), "positive weight"),
])
def test_contrast_refuses_bad_input_in_one_sentence(call: Any, match: str) -> None:
    with pytest.raises(SSSInputError, match=match):
        call()


def test_the_standard_suite_covers_the_issues_scenes() -> None:
    scenes = SUITES["standard"].scenes
    assert {s.model for s in scenes} == {"bunny", "sphere", "torus", "armadillo", "ushape", "gap"}
    assert {s.material for s in scenes} == {"marble,eta=1", "skin1,eta=1", "veined:marble+ketchup,eta=1"}
    assert {s.lighting for s in scenes} == {"front", "back", "side"}
    assert len({s.slug for s in scenes}) == len(scenes)  # one file per scene


def test_front_light_is_on_the_cameras_side_and_back_light_behind() -> None:
    camera = default_camera(load_sphere())
    towards_camera = np.subtract(camera.position, camera.focal_point)
    assert np.dot(scene_light_direction("front"), towards_camera) > 0
    assert np.dot(scene_light_direction("back"), towards_camera) < 0
    with pytest.raises(SSSInputError, match="front"):
        scene_light_direction("above")  # type: ignore[arg-type]


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_quick_suite_end_to_end_then_resumed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "suite"
    code = main(["compare", "--suite", "quick", "--out", str(out), "--method", "dipole"])
    assert code == 0
    rows = read_csv(out / "suite.csv")
    assert tuple(rows[0]) == TABLE_COLUMNS
    labels = [s.label for s in TWO_SCENES.scenes]
    assert [(r["scene"], r["method"]) for r in rows] == [(label, m) for label in labels
                                                         for m in ("dijkstra", "dipole", "path-traced")]
    for row in rows:
        assert float(row["time_s"]) >= 0 and float(row["contrast_stops"]) > 0
        assert float(row["reference_contrast_stops"]) > 0
        if row["method"] == "path-traced":
            assert row["note"] == "reference" and row["relative_rmse"] == ""
            assert float(row["contrast_stops"]) == pytest.approx(float(row["reference_contrast_stops"]))
        else:
            assert 0 < float(row["relative_rmse"]) < 2 and -1 <= float(row["correlation_log_luminance"]) <= 1
            assert float(row["best_scale"]) > 0
            # The reference's noise variance is taken out of the squared error: lower, never higher.
            assert 0 <= float(row["relative_rmse_debiased"]) < float(row["relative_rmse"])
        assert 0.05 < float(row["reference_relative_noise"]) < 1  # 4 spp are noisy
    table = json.loads((out / "suite.json").read_text())
    assert table["complete"] and table["pending"] == [] and len(table["rows"]) == len(rows)
    summary = {entry["method"]: entry for entry in table["summary"]}
    assert set(summary) == {"dijkstra", "dipole"}  # the reference has no figures against itself
    for method, entry in summary.items():
        mine = [r for r in rows if r["method"] == method]
        assert entry["scenes"] == 2
        assert entry["median_relative_rmse"] == pytest.approx(np.median([float(r["relative_rmse"]) for r in mine]),
                                                              rel=1e-3)
        assert entry["median_relative_rmse_debiased"] == pytest.approx(
            np.median([float(r["relative_rmse_debiased"]) for r in mine]), rel=1e-3, abs=1e-4)
        # A 4-spp reference's contrast is inflated by its noise: flagged, and no contrast gap is taken against it.
        back = next(r for r in mine if r["scene"].endswith("back-lit"))
        assert back["reference_contrast_trusted"] == "False"
        assert entry["contrast_scenes"] == 0 and entry["median_back_lit_contrast_gap_stops"] is None
    for scene in TWO_SCENES.scenes:
        assert (out / f"{scene.slug}.png").stat().st_size > 0
        document = json.loads((out / f"{scene.slug}.json").read_text())
        assert document["scene"]["resolution"] == TWO_SCENES.resolution
        assert document["reference_contrast_stops"] == pytest.approx(document["methods"]["path-traced"]["contrast_stops"])
    assert sorted(p.name for p in out.iterdir() if not p.name.endswith((".png", ".json", ".csv"))) == []
    first = capsys.readouterr()
    assert "scene 2/2: torus, skin1, front-lit" in first.err and "| dipole |" in first.out
    assert "median rRMSE" in first.out
    # Its figures come from a 4-spp reference: the report says it is a smoke test before them, and so does its table.
    assert first.out.index("a smoke test") < first.out.index("| dipole |") and "4-spp reference" in first.out
    assert table["smoke_test"] is True

    # Again: nothing is recomputed, and the table is the same.
    panel_times = {p.name: p.stat().st_mtime_ns for p in out.glob("*.png")}
    assert main(["compare", "--suite", "quick", "--out", str(out), "--method", "dipole"]) == 0
    assert "computed 0 scene(s), read back 2" in capsys.readouterr().out
    assert read_csv(out / "suite.csv") == rows
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.png")} == panel_times


class CrashingDipole:
    """A 'dipole' with a bug: the suite notes its failure in the table and goes on."""

    name = "dipole"
    label = "a dipole that crashes"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        raise ZeroDivisionError("oops")


def test_absent_and_failing_methods_get_a_note(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    installed = [m for m in plugins.available_methods() if m != "voxel-diffusion"]
    monkeypatch.setattr(suite_module, "available_methods", lambda: installed)
    monkeypatch.setattr(plugins, "_instances", {"dipole": CrashingDipole()})
    with pytest.warns(SSSWarning, match="dipole"):
        run = run_suite(ONE_SCENE, tmp_path, methods=["voxel-diffusion", "dipole"])
    notes = {row["method"]: row["note"] for row in run.rows}
    assert notes["voxel-diffusion"] == "not available: no such method is installed"
    assert notes["dipole"].startswith("failed: ZeroDivisionError: oops")
    assert notes["dijkstra"] == "" and notes["path-traced"] == "reference"
    assert set(notes) == {"dijkstra", "voxel-diffusion", "dipole", "path-traced"}


def test_ctrl_c_leaves_a_consistent_table_and_the_next_run_finishes_it(tmp_path: Path) -> None:
    second = TWO_SCENES.scenes[1].label

    def interrupt_at_the_second_scene(fraction: float, message: str) -> None:
        if message.startswith(f"scene 2/2: {second}: dijkstra"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_suite(TWO_SCENES, tmp_path, methods=["dijkstra"], progress=interrupt_at_the_second_scene)
    table = json.loads((tmp_path / "suite.json").read_text())
    assert not table["complete"] and table["pending"] == [second]
    assert {row["scene"] for row in table["rows"]} == {TWO_SCENES.scenes[0].label}
    assert len(read_csv(tmp_path / "suite.csv")) == len(table["rows"]) == 2
    assert not (tmp_path / f"{TWO_SCENES.scenes[1].slug}.json").exists()
    assert all(p.suffix in (".json", ".csv", ".png") for p in tmp_path.iterdir())  # no temporary left
    run = run_suite(TWO_SCENES, tmp_path, methods=["dijkstra"])
    assert run.reused == [TWO_SCENES.scenes[0].label] and run.computed == [second]
    assert json.loads((tmp_path / "suite.json").read_text())["complete"]
    # A changed setting (the reference's samples, or the resolution) is another key: computed again.
    assert len(run_suite(TWO_SCENES, tmp_path, methods=["dijkstra"], options={"path-traced": {"spp": 2}}).computed) == 2
    assert len(run_suite(dataclasses.replace(TWO_SCENES, resolution=10), tmp_path, methods=["dijkstra"]).computed) == 2


def test_a_missing_large_model_is_a_row_with_a_note(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sss_core.geometry.models.find_large_model", lambda name: None)
    absent = dataclasses.replace(ONE_SCENE, scenes=(SuiteScene("armadillo", "marble", "back"),))
    run = run_suite(absent, tmp_path)
    assert run.computed == [] and len(run.rows) == 1 and "armadillo.ply is not in" in run.rows[0]["note"]
    assert json.loads((tmp_path / "suite.json").read_text())["complete"]


@pytest.mark.parametrize(("extra", "names", "value", "match"), [
    (["--suite", "huge"], "suite", "huge", "no suite called 'huge'"),
    (["--suite", "quick"], ["--suite", "--out"], None, "name it with --out FOLDER"),
    (["--suite", "quick", "--out", "{file}"], "--out", "a_file.txt", "is a file"),
    (["--suite", "quick", "--out", "{tmp}/missing/suite"], "--out", "missing", "does not exist"),
    (["--suite", "quick", "--out", "{tmp}/s", "--json", "{tmp}/s.json"], ["--json", "--suite"], None,
     "--json cannot be given with --suite"),
    (["--suite", "quick", "--out", "{tmp}/s", "--model", "torus"], ["--model", "--suite"], None,
     "--model cannot be given with --suite"),
    (["--suite", "quick", "--out", "{tmp}/s", "--material", "skin1"], ["--material", "--suite"], None,
     "--material cannot be given"),
    (["--suite", "quick", "--out", "{tmp}/s", "--light-dir", "1,0,0"], ["--light-dir", "--suite"], None,
     "--light-dir cannot be given"),
    (["--suite", "quick", "--out", "{tmp}/s", "--reference", "dipole"], "--reference", "dipole",
     "against path-traced"),
    (["--suite", "quick", "--out", "{tmp}/s", "--method", "cow"], "--method", "cow", "'cow' is not one of them"),
    (["--suite", "quick", "--out", "{tmp}/s", "--spp", "0"], "--spp", "0", "at least 1 sample"),
])
def test_bad_suite_input_is_one_sentence_and_exit_2(extra: list[str], names: str | list[str], value: str | None,
                                                     match: str, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "a_file.txt"
    a_file.write_text("not a folder")
    argv = ["compare", *(item.format(tmp=tmp_path, file=a_file) for item in extra)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in assert_one_sentence_refusal(err, names=names, value=value)
    assert not (tmp_path / "s" / "suite.csv").exists()


def test_the_dipole_gets_mean_coefficients_on_a_veined_scene_or_its_refusal_is_a_note(tmp_path: Path) -> None:
    veined = dataclasses.replace(ONE_SCENE, scenes=(SuiteScene("sphere", "veined:marble+ketchup", "back"),))
    run = run_suite(veined, tmp_path / "mean", methods=["dipole"])
    dipole = next(row for row in run.rows if row["method"] == "dipole")
    assert dipole["note"] == "mean coefficients (the dipole is homogeneous)" and dipole["relative_rmse"] > 0
    # Told to refuse, the dipole's sentence is its row's note, and the suite goes on with the others.
    with pytest.warns(SSSWarning, match="refused"):
        run = run_suite(veined, tmp_path / "refuse", methods=["dipole"],
                        options={"dipole": {"heterogeneous": "refuse"}})
    notes = {row["method"]: row["note"] for row in run.rows}
    assert notes["dipole"].startswith("refused: The dipole models homogeneous materials only")
    assert notes["dijkstra"] == "" and notes["path-traced"] == "reference"


class Refusing:
    name = "refusing"
    label = "a method that refuses every scene"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        raise SSSInputError("This method refuses every scene.")


def test_compare_leaves_out_a_refusing_method_only_when_asked() -> None:
    from sss_core.compare import compare
    from sss_core.pipeline import Pipeline

    scene = Pipeline().update(dataclasses.replace(suite_module.scene_settings(ONE_SCENE, ONE_SCENE.scenes[0]),
                                                  shadow_map_resolution=32))
    with pytest.raises(SSSInputError, match="refuses every scene"):
        compare(scene, ["dijkstra", Refusing()], reference="dijkstra")
    with pytest.warns(SSSWarning, match="refused this scene"):
        result = compare(scene, ["dijkstra", Refusing()], reference="dijkstra", skip_refusals=True)
    assert list(result.results) == ["dijkstra"] and result.skipped == {"refusing": "refused: This method refuses every scene."}
    with pytest.raises(SSSInputError, match="refuses every scene"):  # the reference's refusal still ends it
        compare(scene, ["dijkstra", Refusing()], reference="refusing", skip_refusals=True)
