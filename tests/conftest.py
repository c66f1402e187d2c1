"""Shared test set-up: headless rendering and a fresh numba threading layer."""

from __future__ import annotations

import os
import tempfile

import sss_core  # noqa: F401  (sets NUMBA_THREADING_LAYER, in its one place, before any test imports numba)

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
# The explorer's preferences (recent files, the first-start hint) in a folder of this run's, not the user's.
os.environ.setdefault("SSS_CONFIG_DIR", tempfile.mkdtemp(prefix="sss-config-"))
os.environ.setdefault("SSS_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".sss_cache", "tests"))
