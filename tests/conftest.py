"""Shared test set-up: headless rendering and a fresh numba threading layer."""

from __future__ import annotations

import os

import sss_core  # noqa: F401  (sets NUMBA_THREADING_LAYER, in its one place, before any test imports numba)

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
os.environ.setdefault("SSS_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".sss_cache", "tests"))
