"""Shared test set-up: headless rendering and a fresh numba threading layer."""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
os.environ.setdefault("SSS_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".sss_cache", "tests"))
