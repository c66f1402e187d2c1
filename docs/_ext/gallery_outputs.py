"""What the gallery needs to run the project's own examples unchanged.

The scripts in ``examples/`` write their pictures to ``$SSS_EXAMPLE_OUT`` (the test suite runs them the same
way) instead of keeping figures open, so sphinx-gallery's usual scrapers see nothing. Here each example gets a
fresh output folder before it runs, and a scraper shows every PNG that appeared in it, in the page, after the
block that wrote it.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

_OUTPUT_ROOT = Path(tempfile.mkdtemp(prefix="sss-gallery-"))
_shown: set[Path] = set()


def fresh_output_folder(gallery_conf: dict[str, Any], fname: str | None, when: str) -> None:
    """sphinx-gallery's ``reset_modules`` hook: a new ``$SSS_EXAMPLE_OUT`` and the quick settings per example."""
    if when != "before" or fname is None:
        return
    folder = _OUTPUT_ROOT / Path(fname).stem
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["SSS_EXAMPLE_OUT"] = str(folder)
    # The examples' small sizes (the test suite's), so that building the docs stays a matter of a minute.
    os.environ["SSS_EXAMPLE_QUICK"] = "1"


def png_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """Copy the PNGs the block wrote into the gallery's image folder and return their reST."""
    from sphinx_gallery.scrapers import figure_rst

    folder = Path(os.environ.get("SSS_EXAMPLE_OUT", _OUTPUT_ROOT))
    new = sorted(p for p in folder.rglob("*.png") if p not in _shown)
    targets: list[str] = []
    image_paths = block_vars["image_path_iterator"]
    for png in new:
        _shown.add(png)
        target = Path(next(image_paths))
        shutil.copyfile(png, target)
        targets.append(str(target))
    return figure_rst(targets, gallery_conf["src_dir"])
