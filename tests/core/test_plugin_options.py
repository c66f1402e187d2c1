"""Plugins' typed options: declared once as a dataclass, validated in one place for the CLI, the app and scripts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import pytest

from plugins.dipole.options import DipoleOptions
from plugins.tet_diffusion.options import TetDiffusionOptions
from sss_core.commands.cli import main
from sss_core.compare import compare
from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.plugins import method_options, option, option_help, validate_options
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

from ..refusals import assert_one_sentence_refusal


@dataclass(frozen=True)
class Demo:
    count: int = option(4, minimum=1, maximum=64)
    weight: float = option(1.0, above=0.0)
    ratio: float | None = option(None, minimum=1.0, maximum=3.0)
    mode: Literal["fast", "exact"] = "fast"
    enabled: bool = True
    label: str = "x"


def test_defaults_values_and_an_instance_pass() -> None:
    assert validate_options("demo", Demo, None) == Demo()
    checked = validate_options("demo", Demo, {"count": 8, "weight": 2, "ratio": None, "mode": "exact", "enabled": False})
    assert checked == Demo(count=8, weight=2.0, ratio=None, mode="exact", enabled=False)
    assert isinstance(checked.weight, float)
    assert validate_options("demo", Demo, checked) is checked


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"size": 1}, r"Unknown demo options \['size'\]; the known ones are"),  # unknown key
        ({"count": 0}, "count must be a whole number from 1 to 64; got 0"),  # below the range
        ({"count": 65}, "count must be a whole number from 1 to 64; got 65"),  # above the range
        ({"count": 2.5}, "count must be a whole number"),  # wrong type: a fraction
        ({"count": True}, "count must be a whole number"),  # wrong type: a bool is not a number here
        ({"count": "4"}, "count must be a whole number"),  # wrong type: text
        ({"count": None}, "count must be a whole number"),  # None where it is not optional
        ({"weight": 0.0}, "weight must be a finite number above 0; got 0.0"),  # an exclusive bound
        ({"weight": -1}, "weight must be a finite number above 0"),
        ({"weight": float("nan")}, "weight must be a finite number above 0; got nan"),
        ({"weight": float("inf")}, "weight must be a finite number above 0; got inf"),
        ({"weight": [1.0]}, "weight must be a number"),
        ({"ratio": 0.5}, "ratio must be a finite number from 1 to 3"),
        ({"mode": "slow"}, "mode must be one of fast, exact; got 'slow'"),  # not one of the choices
        ({"enabled": "yes"}, "enabled must be true or false"),
        ({"enabled": 1}, "enabled must be true or false"),
        ({"label": 3}, "label must be text"),
    ],
)
def test_each_class_of_bad_value_is_one_sentence(values: dict[str, Any], message: str) -> None:
    with pytest.raises(SSSInputError, match=message) as caught:
        validate_options("demo", Demo, values)
    text = str(caught.value)
    assert text.startswith("The demo option") or text.startswith("Unknown demo options")
    assert "\n" not in text and text.endswith(".")


def test_options_that_are_not_a_table_are_refused() -> None:
    with pytest.raises(SSSInputError, match="must be a table"):
        validate_options("demo", Demo, [("count", 2)])  # type: ignore[arg-type]


def test_help_lists_every_option_with_its_range_and_choices() -> None:
    lines = option_help(Demo)
    assert lines[0] == "count (int, default 4, from 1 to 64)"
    assert any(line.startswith("mode (fast|exact, default fast") for line in lines)
    assert any(line.startswith("ratio (float, default derived") for line in lines)


@pytest.mark.parametrize(
    ("schema", "values", "message"),
    [
        (DipoleOptions, {"eta": -1}, "dipole option eta must be a finite number from 1 to 3; got -1"),
        (DipoleOptions, {"eta": 0}, "eta must be a finite number from 1 to 3; got 0"),
        (DipoleOptions, {"eta": float("nan")}, "eta must be a finite number"),
        (DipoleOptions, {"cluster_mm": 0}, "cluster_mm must be a finite number above 0"),
        (DipoleOptions, {"boundary": "glass"}, "boundary must be one of index-matched, dielectric"),
        (TetDiffusionOptions, {"solver": "gpu"}, "solver must be one of auto, direct, amg"),
        (TetDiffusionOptions, {"edge_length_fac": 1.0}, "edge_length_fac must be a finite number from 0.001 to 0.5"),
        (TetDiffusionOptions, {"use_cache": "no"}, "use_cache must be true or false"),
        (TetDiffusionOptions, {"target_faces": -5}, "target_faces must be a whole number"),
    ],
)
def test_the_built_in_plugins_declare_their_ranges(schema: type, values: dict[str, Any], message: str) -> None:
    with pytest.raises(SSSInputError, match=message):
        validate_options("dipole" if schema is DipoleOptions else "tet-diffusion", schema, values)


class Untyped:
    """A third-party method without an options dataclass: it gets its mapping as before."""

    name, label = "untyped", "no declared options"


def test_a_method_without_declared_options_gets_its_mapping() -> None:
    assert method_options(Untyped(), {"anything": 1}) == {"anything": 1}  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=12, shadow_map_resolution=32))


def test_compare_checks_options_before_any_method_runs(scene: SceneResult) -> None:
    ran: list[str] = []

    class Recording:
        name, label = "recording", "records that it ran"

        def estimate(self, scene: SceneResult, **_: Any) -> Any:
            ran.append("ran")
            raise AssertionError("must not run")

    with pytest.raises(SSSInputError, match="dipole option eta must be a finite number from 1 to 3; got -1"):
        compare(scene, [Recording(), "dipole"], reference="recording", options={"dipole": {"eta": -1}})
    assert ran == []


@pytest.mark.parametrize(
    ("option_text", "shown", "message"),
    [
        ("dipole.eta=-1", "-1", "The dipole option eta must be a finite number from 1 to 3; got -1."),
        ("dipole.eta=0", "0", "The dipole option eta must be a finite number from 1 to 3; got 0."),
        ("dipole.eta=NaN", "NaN", "The dipole option eta must be a number from 1 to 3; got 'NaN'."),
        ("dipole.eta=nan", "nan", "The dipole option eta must be a number from 1 to 3; got 'nan'."),
        ("dipole.eta=Infinity", "Infinity", "The dipole option eta must be a number from 1 to 3; got 'Infinity'."),
        ("dipole.colour=red", "colour", "Unknown dipole options ['colour']"),  # the name is what is wrong
        ("dipole.cluster_mm=true", "True", "The dipole option cluster_mm must be a number"),  # JSON's true, read
        ("dipole.boundary=2", "2", "The dipole option boundary must be one of index-matched, dielectric; got 2."),
        ("tet-diffusion.volume=maybe", "maybe", "The tet-diffusion option volume must be true or false; got 'maybe'."),
        ("dipole", "dipole", "is not a method option; write METHOD.OPTION=VALUE"),
    ],
)
def test_bad_method_options_on_the_command_line_are_one_sentence_and_exit_2(
        option_text: str, shown: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--model", "sphere", "--resolution", "8", "--method", "dipole,tet-diffusion",
                 "--method-option", option_text])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    method, _, setting = option_text.partition(".")
    name = setting.partition("=")[0]
    assert message in assert_one_sentence_refusal(captured.err, names=[method, name] if name else [method],
                                                  value=shown)


def test_an_option_for_a_method_not_compared_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--model", "sphere", "--resolution", "8", "--method", "dipole",
                 "--method-option", "tet-diffusion.eta=1.3"]) == 2
    err = assert_one_sentence_refusal(capsys.readouterr().err, names=["--method-option", "--method"])
    assert "'tet-diffusion', which is not being compared" in err


def test_an_option_given_twice_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--model", "sphere", "--resolution", "8", "--method", "dipole",
                 "--method-option", "dipole.eta=1.3", "--method-option", "dipole.eta=1.4"]) == 2
    assert "given twice" in assert_one_sentence_refusal(capsys.readouterr().err, names="dipole.eta")


def test_list_methods_shows_the_declared_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--list-methods"]) == 0
    out = capsys.readouterr().out
    assert "dipole" in out and "    eta (float, default derived, from 1 to 3)" in out
    assert "    solver (auto|direct|amg, default auto)" in out


def test_the_options_modules_examples_run() -> None:
    import doctest

    import plugins.dipole.options
    import plugins.tet_diffusion.options

    for module in (plugins.dipole.options, plugins.tet_diffusion.options):
        failures, tried = doctest.testmod(module)
        assert failures == 0 and tried > 0
