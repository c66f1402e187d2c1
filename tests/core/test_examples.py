"""Every script in examples/ runs, as a user would run it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    # This checkout's packages, not whichever checkout is installed in editable mode.
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "SSS_EXAMPLE_OUT": str(tmp_path), "SSS_EXAMPLE_QUICK": "1", "PYTHONPATH": path}
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                         env=env)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]


def test_examples_use_only_the_public_api():
    """Each example imports from ``sss_core`` itself, its public ``sss_core.compare`` package and plugins only."""
    import ast

    public = {"sss_core.compare"}
    for script in EXAMPLES:
        for node in ast.walk(ast.parse(script.read_text())):
            if (isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sss_core.")
                    and node.module not in public):
                raise AssertionError(f"{script.name} imports from {node.module}; use 'from sss_core import ...'")
            if isinstance(node, ast.Import):
                assert not any(alias.name.startswith("sss_core.") for alias in node.names), script.name


def test_the_public_api_table_is_complete_and_coherent():
    """Every exported name resolves to the object of its module, and the table, __all__ and the typing block agree."""
    import ast
    import importlib

    import sss_core

    assert sss_core.__all__ == ["__version__", "numba_environment", *sss_core._EXPORTS]
    for name, module in sss_core._EXPORTS.items():
        assert getattr(sss_core, name) is getattr(importlib.import_module(module), name), name
    source = ast.parse(Path(sss_core.__file__).read_text())
    typing_block = next(node for node in source.body if isinstance(node, ast.If)
                        and ast.unparse(node.test) == "TYPE_CHECKING")
    typed = {(child.module, alias.name) for child in typing_block.body if isinstance(child, ast.ImportFrom)
             for alias in child.names}
    assert typed == {(module, name) for name, module in sss_core._EXPORTS.items()}
    with pytest.raises(AttributeError, match="no attribute 'teapot'"):
        _ = sss_core.teapot
