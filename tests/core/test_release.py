"""The release: one locked environment, one version, the licence and citation, and a wheel that is the product.

The wheel test builds the sdist and wheel from this checkout (offline: the build backend is in the lock), installs
the wheel alone into a new environment outside the checkout whose dependencies are this environment's packages,
and runs ``sss render`` and ``sss-explorer`` from there.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
import tomllib
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
LOCK = ROOT / "requirements" / "lock.txt"


def _pins() -> dict[str, str]:
    pins = {}
    for line in LOCK.read_text().splitlines():
        if line and not line.startswith((" ", "#", "-")):
            name, _, version = line.partition("==")
            assert version, f"the lock's line {line!r} is not an exact pin"
            pins[_canonical(name)] = version.split(";")[0].strip()
    return pins


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_dependency_and_developer_tool_is_pinned_in_the_lock():
    project = _pyproject()["project"]
    wanted = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        wanted += extra
    pins = _pins()
    # The lock is for the tested Python: a requirement whose marker excludes it (tomli before 3.11) is not in it.
    names = {_canonical(requirement.name) for requirement in map(Requirement, wanted)
             if requirement.marker is None or requirement.marker.evaluate()}
    assert {"mypy", "ruff", "import-linter", "pytest", "pytest-qt", "pytest-xvfb", "uv"} <= names
    missing = sorted(name for name in names if name not in pins)
    assert not missing, f"not in requirements/lock.txt (run make lock): {missing}"


def test_the_environment_under_test_is_the_lock():
    """make test runs in what the lock says, package by package (a hand-installed upgrade would show here)."""
    differ = {}
    for name, version in _pins().items():
        try:
            installed = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            installed = None
        if installed != version:
            differ[name] = (version, installed)
    assert not differ, f"installed packages differ from requirements/lock.txt (locked, installed): {differ}"


def test_environment_yml_installs_the_lock_and_nothing_beside_it():
    import yaml

    spec = yaml.safe_load((ROOT / "environment.yml").read_text())
    locked_python = re.search(r"--python-version (\d+\.\d+)", (ROOT / "Makefile").read_text()).group(1)
    *conda, pip = spec["dependencies"]
    assert conda == [f"python={locked_python}", "pip"]
    assert pip == {"pip": ["-r requirements/lock.txt", "-e ."]}


def test_one_version_from_the_package_metadata():
    import sss_core

    version = _pyproject()["project"]["version"]
    assert sss_core.__version__ == importlib.metadata.version("sss-explorer") == version
    for command in ("sss", "sss-explorer"):
        out = subprocess.run([str(BIN / command), "--version"], capture_output=True, text=True, timeout=120)
        assert (out.returncode, out.stdout, out.stderr) == (0, f"{command} {version}\n", "")


def test_licence_changelog_and_citation_agree_with_the_package():
    version = _pyproject()["project"]["version"]
    assert _pyproject()["project"]["license"] == "MIT"
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in licence
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "keepachangelog.com" in changelog
    assert "## [Unreleased]" in changelog and re.search(rf"^## \[{re.escape(version)}\] - \d{{4}}-\d\d-\d\d$",
                                                         changelog, flags=re.M)
    import yaml

    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0" and citation["version"] == version and citation["license"] == "MIT"
    released = re.search(rf"^## \[{re.escape(version)}\] - (\S+)$", changelog, flags=re.M).group(1)
    assert str(citation["date-released"]) == released
    method = citation["references"][0]
    assert {a["family-names"] for a in method["authors"]} == {"Ozawa", "Kubo", "Morishima"}


@pytest.mark.slow
def test_the_wheel_alone_renders_the_bunny_and_opens_the_explorer_outside_the_checkout(tmp_path):
    dist = tmp_path / "dist"
    build = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(dist), str(ROOT)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    (wheel,) = dist.glob("sss_explorer-*.whl")
    (sdist,) = dist.glob("sss_explorer-*.tar.gz")

    held = zipfile.ZipFile(wheel).namelist()
    for module in ("sss_core/commands/cli.py", "app/__main__.py", "plugins/dipole/__init__.py",
                   "plugins/tet_diffusion/ftetwild_worker.py", "sss_core/scenes/presets.py", "app/qt/help.py"):
        assert module in held
    assert not [name for name in held if "__pycache__" in name or name.endswith((".nbi", ".nbc", ".pyc"))]
    assert any(name.endswith("licenses/LICENSE") for name in held)
    with tarfile.open(sdist) as archive:
        names = {name.split("/", 1)[1] for name in archive.getnames() if "/" in name}
    assert {"requirements/lock.txt", "CHANGELOG.md", "CITATION.cff", "examples/explore.ipynb", "LICENSE"} <= names

    # A new environment that sees this one's dependencies (a .pth line is a plain path: this environment's own
    # editable install of the checkout is not activated there) and holds nothing of ours but the wheel.
    env = tmp_path / "env"
    subprocess.run([str(BIN / "uv"), "venv", "--quiet", "--python", sys.executable, str(env)], check=True, timeout=120)
    (site,) = (env / "lib").glob("python*/site-packages")
    deps = next(Path(p) for p in sys.path if p.endswith("site-packages") and Path(p, "numpy").is_dir())
    (site / "dependencies.pth").write_text(f"{deps}\n")
    subprocess.run([str(BIN / "uv"), "pip", "install", "--quiet", "--offline", "--no-deps", "--python",
                    str(env / "bin" / "python"), str(wheel)], check=True, timeout=300)

    work = tmp_path / "elsewhere"
    work.mkdir()
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY", "WAYLAND_DISPLAY")}
    environ["SSS_CACHE_DIR"] = str(tmp_path / "cache")
    where = subprocess.run([str(env / "bin" / "python"), "-c", "import sss_core, app, plugins; "
                            "print(sss_core.__file__, app.__file__, plugins.__file__)"],
                           cwd=work, env=environ, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr
    assert all(path.startswith(str(site)) for path in where.stdout.split()), where.stdout

    render = subprocess.run([str(env / "bin" / "sss"), "render", "--model", "bunny", "--resolution", "24",
                             "--width", "96", "--height", "72", "--out", "bunny.png"],
                            cwd=work, env=environ, capture_output=True, text=True, timeout=600)
    assert render.returncode == 0, render.stderr[-3000:]
    assert (work / "bunny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    explorer = subprocess.run([str(env / "bin" / "sss-explorer"), "--resolution", "24", "--output", "shot/explorer.png"],
                              cwd=work, env=environ, capture_output=True, text=True, timeout=600)
    assert explorer.returncode == 0, explorer.stderr[-3000:]
    assert (work / "shot" / "explorer.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    methods = subprocess.run([str(env / "bin" / "python"), "-c",
                              "import sss_core; print(' '.join(sorted(sss_core.available_methods())))"],
                             cwd=work, env=environ, capture_output=True, text=True, timeout=120)
    assert {"dipole", "tet-diffusion", "voxel-diffusion", "path-traced"} <= set(methods.stdout.split()), methods
