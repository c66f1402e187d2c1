"""The core is a library: no Qt, no GUI, no plugins, checked two ways."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_import_linter_contracts_hold():
    lint = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    out = subprocess.run([lint, str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "broken" not in out.stdout.lower().replace("0 broken", "")


def test_importing_every_core_module_loads_no_qt():
    # Sub-packages (sss_core.compare) too: every module file, as a dotted name.
    modules = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                     for p in (ROOT / "sss_core").rglob("*.py"))
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('PySide6', 'qtpy', 'pyvistaqt', 'app', 'plugins')]\n"
        "print(','.join(bad))\n"
    )
    env = {**os.environ, "QT_API": "pyside6"}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def _layers_contract() -> list[str]:
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layers,) = [c["layers"] for c in config["contracts"] if c["type"] == "layers"]
    return [name.strip() for layer in layers for name in layer.split("|")]


def test_every_room_of_the_core_is_in_the_layers_contract():
    # A new subpackage or top-level module must take its place in the layers, or the contract would not see it.
    rooms = {p.stem if p.is_file() else p.name for p in (ROOT / "sss_core").iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert {f"sss_core.{room}" for room in rooms} == set(_layers_contract())


def test_the_core_keeps_few_modules_at_its_top_level():
    top = sorted(p.name for p in (ROOT / "sss_core").glob("*.py"))
    assert len(top) <= 10, top


def _core_imports(path: Path) -> list[tuple[int, str]]:
    import ast

    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "sss_core":
            found += [(node.lineno, f"{node.module}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names if alias.name.split(".")[0] == "sss_core"]
    return found


def test_plugins_and_the_app_use_only_public_names_of_the_core():
    private = []
    for folder in ("plugins", "app"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for line, name in _core_imports(path):
                if any(part.startswith("_") and part != "__version__" for part in name.split(".")):
                    private.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert private == []


def test_the_private_name_scan_finds_a_private_import(tmp_path):
    # The scan above must be able to fail: a file importing a private name is found.
    sample = tmp_path / "sample.py"
    sample.write_text("from sss_core.lighting.light import _hidden\nimport sss_core.solver._kernels\n")
    assert [name for _, name in _core_imports(sample)] == ["sss_core.lighting.light._hidden", "sss_core.solver._kernels"]


def test_the_methods_in_plugins_use_the_core_only_through_its_plugin_api():
    # What a comparison method may use is exported in one place, sss_core.plugins. A plugin's own benchmark script
    # (bench.py) is a command, not a method: it may use the sss command's public helpers too.
    elsewhere = [f"{path.relative_to(ROOT)}:{line} imports {name}"
                 for path in sorted((ROOT / "plugins").rglob("*.py")) if path.name != "bench.py"
                 for line, name in _core_imports(path)
                 if not name.startswith("sss_core.plugins.")]
    assert elsewhere == []
