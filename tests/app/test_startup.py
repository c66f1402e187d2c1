"""Start-up as a user gets it from an install: subprocesses from a folder outside the checkout.

Optional plugins (the diffusion and path-tracing comparisons) must not be
imported at start-up; without a display the app says so and writes a PNG.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from sss_core import numba_environment

from .conftest import needs_window

OPTIONAL = ("plugins", "mitsuba", "pytetwild")
REPORT = (
    "import json, sys; "
    "print('MODULES=' + json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {optional!r})))"
)


def run_python(code: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    # -I: isolated, as an installed program runs: no current folder on sys.path, no PYTHON* variables.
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
        "rc = main(['sphere', '--resolution', '24', '--output', 'scene.png']); "
        + REPORT.format(optional=set(OPTIONAL) | {"qtpy", "PySide6", "pyvistaqt"})
        + "; sys.exit(rc)"
    )
    done = run_python(code, tmp_path, headless_env())
    assert done.returncode == 0, done.stderr
    assert "no display" in done.stderr and "scene.png" in done.stderr
    # Neither the optional plugins nor Qt are loaded for the headless picture.
    assert imported_optional(done.stdout) == []
    image = np.asarray(Image.open(tmp_path / "scene.png").convert("RGB"))
    assert image.shape == (768, 1024, 3)
    # The sphere, not an empty frame: a good part of the picture differs from the background corner, and the rim
    # towards the light (behind it, above) is lit.
    difference = np.abs(image.astype(int) - image[0, 0].astype(int)).sum(axis=2)
    assert (difference > 15).mean() > 0.1 and image.max() > 100


def test_a_bad_model_gives_one_sentence_and_exit_code_2(tmp_path):
    done = run_python("import sys; from app.__main__ import main; sys.exit(main(['no_such_model']))", tmp_path,
                      headless_env())
    assert done.returncode == 2
    assert "Unknown model 'no_such_model'" in done.stderr and "Traceback" not in done.stderr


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
