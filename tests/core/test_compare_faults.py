"""Faults in a comparison stay with the method that made them; cancelling is the pipeline's Cancelled.

Covers: NaN/inf/wrong-shape output (left out when not the reference, refused when it is), a plugin raising
SystemExit, a reference that is black or negative, --json/--out with the wrong suffix, and should_stop
through a plugin that swallows Exception or even BaseException.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sss_core import plugins
from sss_core.commands.cli import main
from sss_core.compare import compare
from sss_core.errors import Cancelled, SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.warnings import SSSWarning

from ..refusals import assert_one_sentence_refusal


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=12, shadow_map_resolution=32))


class Returns:
    """A method that returns what it is told to (a function of the scene)."""

    label = "returns a fixed answer"

    def __init__(self, name: str, make: Any) -> None:
        self.name, self.make = name, make

    def estimate(self, scene: SceneResult, **_: Any) -> Any:
        return self.make(scene)


def _with(value: float, count: int = 1) -> Any:
    def make(scene: SceneResult) -> MethodEstimate:
        values = np.array(scene.vertex_radiance, dtype=np.float64)
        values.reshape(-1)[:count] = value
        return MethodEstimate(vertex_radiance=values)
    return make


BAD_OUTPUTS = [
    pytest.param(_with(np.nan), "vertex_radiance has 1 NaN or infinite values", id="nan"),
    pytest.param(_with(np.inf, 3), "vertex_radiance has 3 NaN or infinite values", id="inf"),
    pytest.param(lambda s: MethodEstimate(vertex_radiance=s.vertex_radiance, image=np.full((4, 4, 3), np.nan)),
                 "image has 48 NaN or infinite values", id="nan-image"),
    pytest.param(lambda s: MethodEstimate(vertex_radiance=s.vertex_radiance[:5]), "has shape (5, 3)", id="shape"),
    pytest.param(lambda s: s.vertex_radiance, "returned ndarray, not a MethodEstimate", id="not-an-estimate"),
]


@pytest.mark.parametrize(("make", "reason"), BAD_OUTPUTS)
def test_a_bad_output_of_one_method_leaves_it_out_and_the_others_go_on(scene: SceneResult, make: Any,
                                                                     reason: str) -> None:
    double = Returns("double", lambda s: MethodEstimate(vertex_radiance=2.0 * s.vertex_radiance))
    with pytest.warns(SSSWarning, match="'bad' failed and is left out"):
        result = compare(scene, ["dijkstra", Returns("bad", make), double], reference="dijkstra")
    assert list(result.results) == ["dijkstra", "double"] and reason in result.skipped["bad"]
    metrics = result.results["double"].metrics
    assert metrics is not None and metrics["scale"] == pytest.approx(0.5)


@pytest.mark.parametrize(("make", "reason"), BAD_OUTPUTS[:2])
def test_a_bad_output_of_the_reference_is_refused(scene: SceneResult, make: Any, reason: str) -> None:
    with pytest.raises(SSSInputError, match=f"reference method 'bad' failed .*{reason}"):
        compare(scene, ["dijkstra", Returns("bad", make)], reference="bad")


class Exits:
    name, label = "exits", "calls sys.exit"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        raise SystemExit(0)


def test_a_plugin_raising_system_exit_is_that_method_s_failure(scene: SceneResult) -> None:
    with pytest.warns(SSSWarning, match="'exits' failed and is left out: it raised SystemExit"):
        result = compare(scene, ["dijkstra", Exits()], reference="dijkstra")
    assert "SystemExit(0)" in result.skipped["exits"]
    with pytest.raises(SSSInputError, match="reference method 'exits' failed .*SystemExit"):
        compare(scene, ["dijkstra", Exits()], reference="exits")


def test_sss_compare_with_a_plugin_that_exits_writes_its_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(plugins, "_registered", {"exits": Exits, "half": lambda: Returns(
        "half", lambda s: MethodEstimate(vertex_radiance=0.5 * s.vertex_radiance))})
    monkeypatch.setattr(plugins, "_instances", {})
    base = ["compare", "--model", "sphere", "--size-mm", "20", "--resolution", "12", "--shadow-map", "32"]
    code = main([*base, "--method", "half,exits", "--json", str(tmp_path / "c.json")])
    assert code == 0
    # The command says it on one line of stderr (not in Python's warning format, with its source line).
    assert "warning: The comparison method 'exits' failed and is left out" in capsys.readouterr().err
    document = json.loads((tmp_path / "c.json").read_text())
    assert "SystemExit" in document["skipped"]["exits"] and document["methods"]["dijkstra"]["metrics"]
    capsys.readouterr()
    code = main([*base, "--method", "exits", "--json", str(tmp_path / "d.json")])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("sss:")]  # the rest is progress
    assert code == 2 and len(errors) == 1 and "reference method 'exits' failed" in errors[0]
    assert_one_sentence_refusal(errors[0], names="'exits'")
    assert "Traceback" not in err and not (tmp_path / "d.json").exists()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        pytest.param(lambda s: MethodEstimate(vertex_radiance=np.zeros_like(s.vertex_radiance)),
                     "reference method 'ref' is black on every compared sample", id="all-zero"),
        pytest.param(lambda s: MethodEstimate(vertex_radiance=-s.vertex_radiance - 1.0),
                     "reference method 'ref' gave negative radiance", id="negative"),
        pytest.param(_with(-1.0, 1), "gave negative radiance at 1 samples", id="one-negative"),
    ],
)
def test_a_black_or_negative_reference_is_not_a_perfect_match(scene: SceneResult, make: Any, message: str) -> None:
    with pytest.raises(SSSInputError, match=message):
        compare(scene, ["dijkstra", Returns("ref", make)], reference="ref")


def test_an_image_reference_that_is_black_is_refused(scene: SceneResult) -> None:
    black = Returns("black", lambda s: MethodEstimate(vertex_radiance=s.vertex_radiance, image=np.zeros((12, 16, 3))))
    with pytest.raises(SSSInputError, match="'black' is black on every compared sample"):
        compare(scene, ["dijkstra", black], reference="black")


@pytest.mark.parametrize(
    ("flag", "name", "message"),
    [
        ("--json", "x.txt", "give a --json path ending in .json, not"),
        ("--json", "report", "give a --json path ending in .json"),
        ("--out", "x.jpg", "give a --out path ending in .png, not"),
        ("--json", "missing/x.json", "does not exist"),
    ],
)
def test_an_output_path_of_the_wrong_kind_is_refused_before_any_work(
        tmp_path: Path, flag: str, name: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--model", "sphere", "--resolution", "8", "--method", "dijkstra", flag,
                 str(tmp_path / name)])
    err = capsys.readouterr().err
    assert code == 2 and message in assert_one_sentence_refusal(err, names=flag, value=name), err
    assert list(tmp_path.iterdir()) == []


class Swallowing:
    """Reports progress in a loop and swallows whatever its progress callback raises."""

    label = "swallows exceptions"

    def __init__(self, name: str, catch: type[BaseException]) -> None:
        self.name, self.catch, self.reports = name, catch, 0

    def estimate(self, scene: SceneResult, *, progress: Any, **_: Any) -> MethodEstimate:
        for _ in range(5):
            try:
                progress(0.5, "working")
                self.reports += 1
            except self.catch:
                pass
        return MethodEstimate(vertex_radiance=np.asarray(scene.vertex_radiance))


def test_cancelled_is_the_one_mechanism_and_not_an_exception() -> None:
    assert issubclass(Cancelled, BaseException) and not issubclass(Cancelled, Exception)


@pytest.mark.parametrize("catch", [Exception, BaseException])
def test_should_stop_stops_even_a_plugin_that_swallows_errors(scene: SceneResult, catch: type[BaseException]) -> None:
    method = Swallowing("swallowing", catch)
    asked: list[str] = []

    def should_stop(name: str) -> bool:
        asked.append(name)
        return name == "swallowing"

    with pytest.raises(Cancelled, match="swallowing"):
        compare(scene, ["dijkstra", method], reference="dijkstra", should_stop=should_stop)
    assert asked[0] == "dijkstra" and "swallowing" in asked
    assert method.reports == 0  # the first report already stopped it (it went on only where it swallowed that)


def test_a_comparison_that_nobody_stops_runs_to_the_end(scene: SceneResult) -> None:
    method = Swallowing("swallowing", Exception)
    result = compare(scene, ["dijkstra", method], reference="dijkstra", should_stop=lambda name: False)
    assert method.reports == 5 and "swallowing" in result.results


class Interrupted:
    name, label = "interrupted", "Ctrl-C during its work"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        raise KeyboardInterrupt


def test_ctrl_c_in_a_method_is_not_turned_into_a_skipped_method(scene: SceneResult) -> None:
    with pytest.raises(KeyboardInterrupt):
        compare(scene, ["dijkstra", Interrupted()], reference="dijkstra")


def test_every_method_gets_a_progress_callback(scene: SceneResult) -> None:
    got: list[Any] = []

    class Recording:
        name, label = "recording", "records its progress callback"

        def estimate(self, scene: SceneResult, *, progress: Any = None, **_: Any) -> MethodEstimate:
            got.append(progress)
            progress(1.0, "done")
            return MethodEstimate(vertex_radiance=np.asarray(scene.vertex_radiance))

    compare(scene, ["dijkstra", Recording()], reference="dijkstra")  # nobody listens: still a callable
    assert callable(got[0])
