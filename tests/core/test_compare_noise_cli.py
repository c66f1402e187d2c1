"""``sss compare`` and the reference's noise: a method that refuses the scene is skipped, --target-noise refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sss_core.commands.cli import main
from tests.refusals import assert_one_sentence_refusal

SPHERE = ["--model", "sphere", "--size-mm", "20", "--resolution", "12", "--shadow-map", "64"]


def test_a_method_that_cannot_model_the_scene_is_skipped_with_its_reason_and_the_others_finish(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "veined.json"
    code = main(["compare", *SPHERE, "--material", "veined:marble+ketchup", "--method", "voxel-diffusion,dipole",
                 "--json", str(report)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    document = json.loads(report.read_text())
    assert document["reference"] == "voxel-diffusion"
    assert set(document["methods"]) == {"voxel-diffusion", "dijkstra"}  # the others finished
    reason = document["skipped"]["dipole"]
    assert reason.startswith("refused: The dipole models homogeneous materials only") and "heterogeneous='mean'" in reason
    assert document["methods"]["dijkstra"]["metrics"]["relative_rmse"] > 0
    # Said once, on a line of its own, and in the table; not as a Python warning with its source line.
    assert captured.err.count("warning: The comparison method 'dipole' refused this scene") == 1
    assert "SSSWarning" not in captured.err
    assert "dipole" in captured.out and "skipped: refused: The dipole models" in captured.out
    # A deterministic reference has no noise: nothing to take out, the debiased figure is the raw one.
    assert document["reference_relative_noise"] is None
    metrics = document["methods"]["dijkstra"]["metrics"]
    assert metrics["relative_rmse_debiased"] == pytest.approx(metrics["relative_rmse"])
    assert document["reference_contrast_trusted"] is True


def test_the_reference_that_refuses_still_ends_the_comparison_in_one_sentence(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", *SPHERE, "--material", "veined:marble+ketchup", "--method", "dipole"]) == 2
    last = capsys.readouterr().err.splitlines()[-1]  # after the progress lines
    assert "homogeneous materials only" in assert_one_sentence_refusal(last, names="dipole")


@pytest.mark.parametrize("value", ["0", "-0.05", "1.5", "nan", "inf", "five"])
def test_a_bad_target_noise_is_one_sentence(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", *SPHERE, "--method", "path-traced", f"--target-noise={value}"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert_one_sentence_refusal(captured.err, names="--target-noise", value=value)


def test_a_target_noise_without_a_path_traced_method_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", *SPHERE, "--method", "dipole", "--target-noise", "0.05"]) == 2
    err = assert_one_sentence_refusal(capsys.readouterr().err, names=["--target-noise", "--method path-traced"],
                                      value="0.05")
    assert "no path-traced method is compared" in err


def test_a_bad_target_noise_for_the_suite_is_refused_before_any_scene(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--suite", "quick", "--out", str(tmp_path / "suite"), "--target-noise", "-1"]) == 2
    assert_one_sentence_refusal(capsys.readouterr().err, names="--target-noise", value="-1")
    assert not (tmp_path / "suite").exists()


def test_the_path_traced_option_refuses_a_bad_target_too(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mitsuba")
    assert main(["compare", *SPHERE, "--method", "path-traced", "--method-option",
                 "path-traced.target_noise=0"]) == 2
    err = assert_one_sentence_refusal(capsys.readouterr().err, names="target_noise", value="0")
    assert "above 0" in err
