"""Shared test set-up: headless rendering, a fresh numba threading layer, and the ``data`` marker's skip.

``@pytest.mark.data("dragon", ...)`` marks a test that needs those optional scans of ``../shared/data`` (or
``$SSS_DATA_DIR``): it is skipped, with the missing files named, when they are not there, and
``-m "not data"`` leaves all of them out.
"""

from __future__ import annotations

import os
import tempfile

import pytest

import sss_core  # noqa: F401  (sets NUMBA_THREADING_LAYER, in its one place, before any test imports numba)

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
# The explorer's preferences (recent files, the first-start hint) in a folder of this run's, not the user's.
os.environ.setdefault("SSS_CONFIG_DIR", tempfile.mkdtemp(prefix="sss-config-"))
os.environ.setdefault("SSS_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".sss_cache", "tests"))


def pytest_runtest_setup(item: pytest.Item) -> None:
    marker = item.get_closest_marker("data")
    if marker is None:
        return
    from sss_core.geometry.models import LARGE_MODELS, find_large_model

    names = marker.args or LARGE_MODELS
    missing = [f"{name}.ply" for name in names if find_large_model(name) is None]
    if missing:
        pytest.skip(f"needs the optional data: {', '.join(missing)} is not in $SSS_DATA_DIR or ../shared/data")
