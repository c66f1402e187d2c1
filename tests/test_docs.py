"""The docs site builds, offline, with warnings as errors; the README stays a front page whose links work."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GENERATED = ("_build", "gallery", "api/generated", "sg_execution_times.rst")


@pytest.mark.slow
def test_the_docs_build_without_a_warning(tmp_path):
    """The whole site, gallery included (its examples run), built as ``make docs`` builds it, into a copy.

    The copy of ``docs/`` keeps sphinx-gallery's and autosummary's generated pages out of the working tree
    and starts without their cache, so every example runs again.
    """
    source = tmp_path / "docs"
    shutil.copytree(DOCS, source, ignore=lambda folder, names: [
        name for name in names if (Path(folder) / name).relative_to(DOCS).as_posix() in GENERATED])
    html = tmp_path / "html"
    env = {**os.environ, "SSS_DOCS_CHECKOUT": str(ROOT),
           "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}
    start = time.perf_counter()
    build = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                            str(source), str(html)], capture_output=True, text=True, env=env, timeout=1200)
    print(f"docs built in {time.perf_counter() - start:.0f} s")  # shown with -rP; a figure, never asserted
    # -W makes any warning an error; Sphinx's own messages all say WARNING or ERROR, so none may appear at all.
    messages = [line for line in build.stderr.splitlines() if re.search(r"\b(WARNING|ERROR|CRITICAL)\b", line)]
    assert build.returncode == 0 and not messages, build.stdout[-3000:] + build.stderr[-6000:]

    # The parts that are generated: an API page per public name, the gallery's pages with the pictures the
    # examples wrote, and each command's options read from its parser.
    pipeline = (html / "api" / "generated" / "sss_core.Pipeline.html").read_text()
    assert "update" in pipeline and "Examples" in pipeline
    bunny = (html / "gallery" / "render_bunny.html").read_text()
    assert re.search(r'<img [^>]*src="../_images/sphx_glr_render_bunny_001\.png"', bunny), bunny[-2000:]
    assert (html / "_images" / "sphx_glr_render_bunny_001.png").stat().st_size > 1000
    commands = (html / "commands.html").read_text()
    for command in ("render", "bench", "animate", "compare", "sweep", "teach"):
        assert f"usage: sss {command}" in commands, command
    assert "usage: sss-explorer" in (html / "explorer.html").read_text()


def test_every_public_name_has_an_api_page():
    """Each name of ``sss_core.__all__`` is listed on the API reference, which documents nothing else of it."""
    import sss_core

    text = (DOCS / "api" / "index.md").read_text()
    listed = set(re.findall(r"^   (\w+)$", text, flags=re.MULTILINE))
    assert listed == set(sss_core.__all__) - {"__version__"}


def test_the_readme_is_a_front_page_whose_links_work():
    """At most 300 lines, and every relative link and picture of it points at a file of the checkout."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert len(local) >= 10, local
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing
    for command in ("make run", "make test"):
        assert command in text
