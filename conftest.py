"""Collection rules for the doctests in the packages: the optional gpu backend's kernels need Warp to import."""

from __future__ import annotations

import importlib.util

collect_ignore = [] if importlib.util.find_spec("warp") else ["sss_core/backends/gpu/kernels.py"]
