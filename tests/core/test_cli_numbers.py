"""Every numeric option of every ``sss`` subcommand refuses a bad number in one sentence, with exit code 2.

Through the real entry point in-process (``main(argv)``): the exit code, one
sentence on stderr that names the option and echoes the bad value as typed
(:func:`tests.refusals.assert_one_sentence_refusal`), no traceback and no
numpy warning before the sentence. The
bad values are refused while the options are read, or by the core's own
check before any heavy work, so each case costs milliseconds.
"""

from __future__ import annotations

import argparse
import warnings

import pytest

import sss_core.pipeline
from sss_core.cli import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, build_parser, main

from ..refusals import assert_one_sentence_refusal, one_sentence

#: Values no numeric option accepts.
NOT_NUMBERS = ["nan", "inf", "-inf", "1e300", "-1e300", "abc", ""]

#: Per option: values out of its range (besides NOT_NUMBERS), and what the option needs to be checked at all.
OUT_OF_RANGE: dict[str, list[str]] = {
    "--resolution": ["0", "-3", "4", "513", "1e9", "12.5"],
    "--size-mm": ["0", "-5", "1e7"],
    "--mm-per-unit": ["0", "-1", "1e10"],
    "--intensity": ["0", "-1", "1e7"],
    "--shadow-map": ["0", "3", "100000", "64.5"],
    "--width": ["0", "-1", "15", "9000"],
    "--height": ["0", "8193"],
    "--azimuth": ["361", "-1000"],
    "--elevation": ["91", "-90.5"],
    "--zoom": ["0", "-1", "1000"],
    "--view-angle": ["0", "171"],
    "--exposure": ["31", "-40"],
    "--repeats": ["0", "-2", "1.5"],
    "--frames": ["0", "-1", "10001", "2.5"],
    "--amplitude": ["-50", "1e6"],
    "--speed": ["-1", "1e6"],
    "--fps": ["0", "-24", "1000"],
    "--neighbourhood": ["0", "7", "27", "124", "98.0"],
    "--workers": ["0", "-1", "1025", "2.5"],
    "--connect-timeout": ["0", "-1", "601"],
    "--index": ["-1", "14", "1000", "2.5"],
    "--temperature": ["-1", "-0.001", "100.5"],
}
VECTORS: dict[str, list[str]] = {
    "--light-dir": ["0,0,0", "1,2", "1,2,3,4", "1e300,0,0", "nan,0,1", "a,b,c", "1,,0"],
    "--light-pos": ["1e300,0,0", "0,inf,0", "1,2", "x,y,z"],
    "--light-colour": ["-1,1,1", "0,0,0", "nan,1,1", "1e300,1,1", "1,1"],
    "--pick": ["1e300,0,0", "nan,0,0", "1,2", "x,y,z"],
}
#: What each subcommand needs besides the bad option, so that nothing else is wrong.
BASE = {
    "render": ["--model", "sphere", "--resolution", "12", "--shadow-map", "64", "--json", "unused.json"],
    "animate": ["--model", "sphere", "--deform", "twist", "--resolution", "12", "--shadow-map", "64", "--frames", "2"],
    "bench": ["--models", "sphere", "--resolutions", "12", "--repeats", "1", "--no-scipy"],
    "compare": ["--model", "sphere", "--resolution", "12", "--shadow-map", "64"],
    "sweep": ["--dry-run"],  # the bad number is refused while the options are read, before any spec is needed
    "teach": ["--graph", "slice", "--model", "sphere", "--resolution", "12", "--shadow-map", "64"],
}
#: Options that make sense only with another one.
NEEDS = {"--amplitude": ["--deform", "twist"], "--speed": ["--deform", "twist"]}


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _numeric_options(subparser: argparse.ArgumentParser) -> list[str]:
    return [action.option_strings[-1] for action in subparser._actions
            if action.option_strings and action.type is not None and action.type is not str]


def _cases() -> list[tuple[str, str, str]]:
    cases = []
    for command, subparser in _subcommands().items():
        for option in _numeric_options(subparser):
            values = VECTORS[option] if option in VECTORS else NOT_NUMBERS + OUT_OF_RANGE.get(option, [])
            cases += [(command, option, value) for value in values]
    return cases


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning before the sentence fails the test
        code = main(argv)
    captured = capsys.readouterr()
    assert code == EXIT_BAD_INPUT, (argv, captured.err)
    assert captured.err.startswith("sss: ") and captured.err.endswith("\n"), captured.err
    one_sentence(captured.err)
    return captured.err


def test_every_numeric_option_is_in_the_table():
    """A new numeric option must come with its bad values here (and a check of them)."""
    known = set(OUT_OF_RANGE) | set(VECTORS) | {"--spp"}
    for command, subparser in _subcommands().items():
        missing = set(_numeric_options(subparser)) - known
        assert not missing, f"sss {command}: numeric options without bad values in this test: {sorted(missing)}"


@pytest.mark.parametrize(("command", "option", "value"), _cases())
def test_a_bad_number_is_one_sentence_and_exit_2(command, option, value, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [command, *BASE[command], *NEEDS.get(option, [])]
    if command == "bench" and option == "--resolution":
        argv = [a for a in argv if a not in ("--resolutions", "12")]
    err = _refused([*argv, f"{option}={value}"], capsys)
    assert_one_sentence_refusal(err, names=option, value=value)
    assert not list(tmp_path.iterdir()), "a refused command wrote a file"


@pytest.mark.parametrize("command", ["animate", "bench"])
@pytest.mark.parametrize(("deformer", "amplitude"), [("wave", "0.3"), ("bend", "-1.2"), ("squash", "0.75")])
def test_an_amplitude_beyond_the_chosen_deformer_names_both_options(command, deformer, amplitude, capsys, tmp_path,
                                                                      monkeypatch):
    """Within the largest deformer's range (what the option's type checks) but beyond this deformer's own."""
    monkeypatch.chdir(tmp_path)
    argv = [a for a in BASE[command] if a not in ("--deform", "twist")]
    err = _refused([command, *argv, "--deform", deformer, f"--amplitude={amplitude}"], capsys)
    assert_one_sentence_refusal(err, names=("--amplitude", f"--deform {deformer}"), value=amplitude)


@pytest.mark.parametrize("axis", ["x", "z"])
def test_teach_names_index_for_a_layer_outside_the_grid(axis, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = _refused(["teach", *BASE["teach"], "--axis", axis, "--index", "14"], capsys)
    assert_one_sentence_refusal(err, names="--index", value="14")
    assert "from 0 to 13" in err  # 12 voxels and a padding voxel each side


@pytest.mark.parametrize("command", ["bench", "animate"])
@pytest.mark.parametrize("json_path", ["figures.txt", "missing/figures.json", "."])
def test_a_bad_json_path_is_refused_before_any_work(command, json_path, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = _refused([command, *BASE[command], "--json", json_path], capsys)
    assert_one_sentence_refusal(err, names="--json", value=json_path)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("value", ["abc", "64,abc", "64,,128", "64,1000", "0", "nan", "1e9"])
def test_bench_resolutions_lists_are_checked(value, capsys):
    err = _refused(["bench", "--models", "sphere", "--resolutions", value, "--repeats", "1"], capsys)
    assert_one_sentence_refusal(err, names="--resolutions", value=value.split(",")[-1] if ",," not in value else "")


@pytest.mark.parametrize(
    ("args", "names", "message"),
    [
        (["--model", "missing.ply"], "mesh file", "does not exist"),
        (["--model", "teapot"], "model", "Unknown model"),
        (["--material", "jade"], "material", "Unknown material"),
        (["--light-dir", "0,0,0"], "--light-dir", "not all zero"),
        (["--light-dir", "1,2"], "--light-dir", "three comma-separated numbers"),
        (["--intensity", "-1"], "--intensity", "above 0"),
        (["--size-mm", "-5"], "--size-mm", "from 0.001"),
        (["--out", "/nonexistent/folder/x.png"], "--out", "does not exist"),
        (["--out", "image.jpg"], "--out", "should end in .png"),
        (["--json", "stats.txt"], "--json", "should end in .json"),
        (["--fields", "fields.vtk"], "--fields", "should end in .vti"),
        (["--surface", "."], "--surface", "should end in .vtp"),
    ],
)
def test_render_refuses_bad_input_before_computing(args, names, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model = [] if "--model" in args else ["--model", "sphere"]
    err = _refused(["render", *model, "--resolution", "12", "--shadow-map", "64", *args], capsys)
    assert message in assert_one_sentence_refusal(err, names=names, value=args[1])
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("fault", "code", "message"),
    [
        (SystemExit(0), EXIT_INTERNAL_ERROR, "internal error: SystemExit"),
        (SystemExit("plugin quit"), EXIT_INTERNAL_ERROR, "internal error: SystemExit"),
        (RuntimeError("kernel\nfailed\n  badly"), EXIT_INTERNAL_ERROR, "internal error: RuntimeError: kernel failed badly"),
        (ZeroDivisionError("division by zero"), EXIT_INTERNAL_ERROR, "please report it"),
        (MemoryError(), EXIT_BAD_INPUT, "not enough memory"),
    ],
)
def test_an_unexpected_fault_is_one_line_and_a_non_zero_exit(fault, code, message, capsys, monkeypatch, tmp_path):
    """Fault injection: the pipeline (where plugins and libraries run) raises what a broken component would."""
    monkeypatch.chdir(tmp_path)

    def broken(settings):
        raise fault

    monkeypatch.delenv("SSS_DEBUG", raising=False)
    monkeypatch.setattr(sss_core.pipeline, "run_scene", broken)
    assert main(["render", "--model", "sphere", "--resolution", "12", "--json", "x.json"]) == code
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_sss_debug_shows_the_traceback_of_an_internal_error(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    def broken(settings):
        raise RuntimeError("boom")

    monkeypatch.setenv("SSS_DEBUG", "1")
    monkeypatch.setattr(sss_core.pipeline, "run_scene", broken)
    with pytest.raises(RuntimeError, match="boom"):
        main(["render", "--model", "sphere", "--resolution", "12", "--json", "x.json"])


def test_help_exits_0(capsys):
    assert main(["render", "--help"]) == 0
    assert "--exposure" in capsys.readouterr().out
