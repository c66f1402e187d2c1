"""The project's own static checks: mypy strict on sss_core and plugins, ruff on everything."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


@pytest.mark.slow
def test_mypy_strict_on_the_core_and_the_plugins():
    out = subprocess.run([str(BIN / "mypy"), "--config-file", str(ROOT / "pyproject.toml")], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]


def test_ruff_finds_nothing():
    out = subprocess.run([str(BIN / "ruff"), "check", "sss_core", "plugins", "app", "tests", "examples"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:]
