"""Start-up as a user gets it from an install: subprocesses from a folder outside the checkout.

Optional plugins (the diffusion and path-tracing comparisons) must not be
imported at start-up; without a display the app says so and writes a PNG.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sss_core import numba_environment

from ..refusals import assert_one_sentence_refusal
from .conftest import needs_window

OPTIONAL = ("plugins", "mitsuba", "pytetwild")
REPORT = (
    "import json, sys; "
    "print('MODULES=' + json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {optional!r})))"
)


#: The checkout under test, which may not be the one the environment's editable install points at.
ROOT = Path(__file__).resolve().parents[2]


def run_python(code: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    # -I: isolated, as an installed program runs: no current folder on sys.path, no PYTHON* variables; then this
    # checkout's packages first, so the test runs the code under test.
    code = f"import sys; sys.path.insert(0, {str(ROOT)!r})\n" + code
    return subprocess.run([sys.executable, "-I", "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def imported_optional(stdout: str) -> list[str]:
    line = [text for text in stdout.splitlines() if text.startswith("MODULES=")][-1]
    return json.loads(line.removeprefix("MODULES="))


def headless_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    env.update(numba_environment())
    return env


def test_without_a_display_it_says_so_and_writes_a_png(tmp_path):
    code = (
        "import sys; from app.__main__ import main; "
        "rc = main(['sphere', '--resolution', '24', '--output', 'out/scene.png']); "
        + REPORT.format(optional=set(OPTIONAL) | {"qtpy", "PySide6", "pyvistaqt"})
        + "; sys.exit(rc)"
    )
    done = run_python(code, tmp_path, headless_env())
    assert done.returncode == 0, done.stderr
    assert "no display" in done.stderr and "wrote out/scene.png" in done.stderr
    # VTK is asked for its offscreen window first, so it never tries X and prints no warning about it.
    assert "bad X server" not in done.stderr and "\x1b[" not in done.stderr
    # Neither the optional plugins nor Qt are loaded for the headless picture.
    assert imported_optional(done.stdout) == []
    # The missing folder was made, and only the picture is in it (no temporary file left beside it).
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["scene.png"]
    image = np.asarray(Image.open(tmp_path / "out" / "scene.png").convert("RGB"))
    assert image.shape == (768, 1024, 3)
    # The sphere, not an empty frame: a good part of the picture differs from the background corner, and the rim
    # towards the light (behind it, above) is lit.
    difference = np.abs(image.astype(int) - image[0, 0].astype(int)).sum(axis=2)
    assert (difference > 15).mean() > 0.1 and image.max() > 100
    # `sss render` draws the same default scene with the same renderer and camera: the same object, pixel for
    # pixel, on the core's own background (the explorer's picture has the window's).
    done = run_python("import sys; from sss_core.commands.cli import main; sys.exit(main(['render', '--model', "
                      "'sphere', '--resolution', '24', '--width', '1024', '--height', '768', '--out', 'core.png']))",
                      tmp_path, headless_env())
    assert done.returncode == 0, done.stderr
    core = np.asarray(Image.open(tmp_path / "core.png").convert("RGB")).astype(int)
    explorer = image.astype(int)
    assert (explorer[0, 0] != core[0, 0]).any()
    on_object = (explorer != explorer[0, 0]).any(axis=2) & (core != core[0, 0]).any(axis=2)
    inside = on_object.copy()  # no background blended into the pixel: its four neighbours are on the object too
    inside[1:-1, 1:-1] &= on_object[:-2, 1:-1] & on_object[2:, 1:-1] & on_object[1:-1, :-2] & on_object[1:-1, 2:]
    assert inside.mean() > 0.1
    assert np.abs(explorer - core).max(axis=2)[inside].max() <= 1


def test_a_bad_model_gives_one_sentence_and_exit_code_2(tmp_path):
    done = run_python("import sys; from app.__main__ import main; sys.exit(main(['no_such_model']))", tmp_path,
                      headless_env())
    assert done.returncode == 2
    assert "no display" in done.stderr.splitlines()[0] and "Traceback" not in done.stderr
    last = done.stderr.splitlines()[-1]  # after the note that no display is there
    assert "Unknown model" in assert_one_sentence_refusal(last, names="model", value="'no_such_model'")


@needs_window
def test_window_start_up_loads_no_optional_plugin(tmp_path):
    code = (
        "import sys\n"
        "from qtpy import QtWidgets\n"
        "app = QtWidgets.QApplication(sys.argv[:1])\n"
        "from dataclasses import replace\n"
        "from app.main_window import MainWindow\n"
        "from app.state import default_settings\n"
        "window = MainWindow(replace(default_settings(24), model='sphere', shadow_map_resolution=128))\n"
        "window.show()\n"
        "assert window.wait_for_result(120)\n"
        "print('RESULT', window.state.result.grid.shape)\n"
        + REPORT.format(optional=set(OPTIONAL))
        + "\nwindow.close()\n"
    )
    env = dict(os.environ, **numba_environment(), QT_QPA_PLATFORM="xcb")
    done = run_python(code, tmp_path, env)
    assert done.returncode == 0, done.stderr
    assert "RESULT (26, 26, 26)" in done.stdout
    assert imported_optional(done.stdout) == []


def test_console_script_and_module_entry_point(tmp_path):
    script = Path(sys.executable).with_name("sss-explorer")
    assert script.exists(), "the sss-explorer console script is not installed; reinstall the project"
    for command in ([str(script), "--help"], [sys.executable, "-I", "-m", "app", "--help"]):
        done = subprocess.run(command, cwd=tmp_path, env=headless_env(), capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert "usage: sss-explorer" in done.stdout and "--resolution" in done.stdout


def test_without_a_display_an_output_that_cannot_be_written_is_one_sentence(tmp_path):
    (tmp_path / "taken").write_text("a file where the folder should be\n")
    code = ("import sys; from app.__main__ import main; "
            "sys.exit(main(['sphere', '--resolution', '12', '--output', 'taken/scene.png']))")
    done = run_python(code, tmp_path, headless_env())
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    last = done.stderr.strip().splitlines()[-1]  # after the note that no display is there
    assert last.startswith("sss-explorer: ")
    assert_one_sentence_refusal(last, value="taken")
    assert (tmp_path / "taken").read_text() == "a file where the folder should be\n"


def test_without_a_display_an_output_that_is_no_picture_is_refused_before_any_work(tmp_path):
    code = ("import sys; from app.__main__ import main; "
            "sys.exit(main(['no_such_model', '--output', 'scene.gif']))")
    done = run_python(code, tmp_path, headless_env())
    assert done.returncode == 2, done.stderr
    assert_one_sentence_refusal(done.stderr, names="picture", value="'scene.gif'")
    # One line, about the name (checked before the model, so before any work), and nothing written.
    assert done.stderr.strip().splitlines() == [
        "sss-explorer: The picture 'scene.gif' must end in .png, .jpg, .jpeg, .bmp, .tif or .tiff; give a name such "
        "as 'scene.png'."
    ]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("option", "value", "says"),
    [
        ("--resolution", "0", "from 8 to 512"),
        ("--resolution", "-3", "from 8 to 512"),
        ("--resolution", "abc", "whole number"),
        ("--resolution", "1e9", "whole number"),
        ("--resolution", "100000", "from 8 to 512"),
        ("--exposure", "nan", "'nan' is not a finite number"),
        ("--exposure", "inf", "'inf' is not a finite number"),
        ("--exposure", "1e300", "from -20 to 40 stops"),
        ("--exposure", "-30", "from -20 to 40 stops"),
        ("--exposure", "bright", "'bright' is not a number"),
    ],
)
def test_a_bad_number_on_the_command_line_is_one_line_and_exit_code_2(capsys, option, value, says):
    from app.__main__ import main

    with pytest.raises(SystemExit) as stopped:
        main(["sphere", option, value])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"sss-explorer: Argument {option}: "), err  # one sentence, not argparse's usage lines
    assert says in assert_one_sentence_refusal(err, names=option, value=value)


def test_make_run_writes_where_the_makefile_says():
    makefile = (ROOT / "Makefile").read_text()
    promised = re.search(r"make run .*no display: render it to (\S+?)[,)]", makefile)
    recipe = re.search(r"^run:.*\n\t(.+)$", makefile, re.MULTILINE)
    assert promised and recipe, "the Makefile's run target or its comment has moved"
    written = re.search(r"--output (\S+)", recipe.group(1))
    assert written is not None and written.group(1) == promised.group(1) == "out/bunny.png"
    assert "sss-explorer" in recipe.group(1)


def test_the_screenshot_script_has_a_real_command_line(tmp_path):
    command = [sys.executable, "-I", "-c", f"import sys, runpy; sys.path.insert(0, {str(ROOT)!r}); "
               "runpy.run_module('app.screenshots', run_name='__main__')"]
    done = subprocess.run([*command, "--help"], cwd=tmp_path, env=headless_env(), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage: python -m app.screenshots" in done.stdout and "compare" in done.stdout and "--out" in done.stdout
    done = subprocess.run([*command, "backlit", "--help-me"], cwd=tmp_path, env=headless_env(), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and "unrecognized arguments: --help-me" in done.stderr
    done = subprocess.run([*command, "bogus"], cwd=tmp_path, env=headless_env(), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and "there is no screenshot named 'bogus'" in done.stderr.splitlines()[-1]
    assert not list(tmp_path.iterdir())  # nothing was written, no X server was started for it
