"""Collection rules for the doctests in the packages, and numba-cuda's simulator for the gpu backend's tests.

The gpu backend's kernels run on numba-cuda's simulator here unless
``NUMBA_ENABLE_CUDASIM`` is set already (``scripts/device-check-gpu.sh`` sets
it to 0 to run them on a real GPU). numba reads the variable when it is first
imported, and this file is loaded before any test module, so the simulator
is on for the whole run (and for the processes the tests start); it changes
nothing for the numba CPU kernels, and ``--backend auto`` never picks it.
"""

from __future__ import annotations

import importlib.util
import os
import sys

os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")
if "numba" in sys.modules:  # imported by a pytest plugin already: read the variable again
    from numba.core import config as _numba_config

    _numba_config.reload_config()

collect_ignore = ([] if importlib.util.find_spec("numba_cuda")
                  else ["sss_core/backends/gpu/kernels.py", "sss_core/backends/gpu/seed_sum_kernels.py"])
