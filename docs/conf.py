"""Sphinx configuration of the SSS Explorer docs (``make docs``: warnings are errors, nothing is fetched).

Pages are MyST Markdown; the API reference is autodoc + autosummary with numpydoc; the gallery is
sphinx-gallery running the scripts in ``examples/`` with the small settings the test suite uses.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
# The checkout whose code and examples the docs describe: this folder's parent, unless the test suite builds a
# copy of docs/ elsewhere (so that its generated pages never touch the working tree) and names the checkout.
ROOT = Path(os.environ.get("SSS_DOCS_CHECKOUT") or DOCS.parent).resolve()
# This checkout's packages first (not an editable install of another one), then the local extensions.
sys.path[:0] = [str(ROOT), str(DOCS / "_ext")]
os.environ.setdefault("SSS_EXAMPLE_QUICK", "1")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

import sss_core  # noqa: E402

project = "SSS Explorer"
author = "The SSS Explorer developers"
copyright = "2026, The SSS Explorer developers (MIT licence)"
release = sss_core.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "cli_help",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "screenshots", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip",
                    "gallery/*.json", "gallery/*.codeobj.json"]
templates_path = ["_templates"]

# MyST: $…$ maths, ::: fences, heading anchors for links such as [exports](exports.md#the-vti-fields).
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# The API reference: one page per public name, generated at build time into api/generated/ (not committed).
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections give the types; signatures stay readable
numpydoc_show_class_members = False  # the class template lists the members itself
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# The gallery: every script in examples/ runs as the page is built (see the gallery's header for what runs).
sphinx_gallery_conf = {
    "examples_dirs": [str(ROOT / "examples")],
    "gallery_dirs": ["gallery"],
    "filename_pattern": r".*\.py$",
    "ignore_pattern": r"__init__\.py",
    "image_scrapers": ("gallery_outputs.png_scraper",),
    "reset_modules": ("gallery_outputs.fresh_output_folder",),
    "reset_modules_order": "before",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "plot_gallery": "True",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "capture_repr": (),
    "matplotlib_animations": False,
}

html_theme = "pydata_sphinx_theme"
html_title = "SSS Explorer"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "icon_links": [],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False
html_last_updated_fmt = None
# Offline: no intersphinx, nothing fetched at build time (the theme's fonts and scripts are bundled).
