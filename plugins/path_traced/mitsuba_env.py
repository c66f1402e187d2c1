"""Finding an LLVM for Dr.Jit and choosing the Mitsuba 3 variant.

Mitsuba's vectorized CPU variants (``llvm_ad_*``) JIT-compile through an LLVM
shared library found at run time. Dr.Jit looks for ``libLLVM.so`` unless
``DRJIT_LIBLLVM_PATH`` names one; Debian installs it as
``libLLVM-19.so`` (package ``libllvm19``), which Dr.Jit does not find by
itself, and LLVM 14 is too old for it. So before Mitsuba is first imported we
point ``DRJIT_LIBLLVM_PATH`` at the newest usable library we can find, unless
the user has set it to a file that exists. Without any LLVM the scalar
``scalar_rgb`` variant still works (much slower).

The reference renders one colour channel at a time with a grey medium (see
:mod:`plugins.path_traced.method`), so ``llvm_ad_mono`` is preferred: it does
a third of the arithmetic of ``llvm_ad_rgb`` for the same result.
"""

from __future__ import annotations

import glob
import os
import re
import threading
from typing import Any

#: In order of preference.
JIT_VARIANTS = ("llvm_ad_mono", "llvm_ad_rgb")
SCALAR_VARIANT = "scalar_rgb"
#: Dr.Jit needs LLVM 15 or newer (``libLLVM-14`` loads but fails to initialise).
MIN_LLVM_MAJOR = 15

_LLVM_GLOBS = (
    "/usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
    "/opt/homebrew/opt/llvm/lib/libLLVM.dylib",
    "/usr/local/opt/llvm/lib/libLLVM.dylib",
)

_lock = threading.Lock()
_chosen: str | None = None


def _llvm_major(path: str) -> int:
    """The LLVM major version in a library's file name or folder (0 when none is written there)."""
    name = os.path.basename(path)
    for pattern, text in ((r"libLLVM-(\d+)", name), (r"libLLVM\.so\.(\d+)", name), (r"llvm-(\d+)", path)):
        match = re.search(pattern, text)
        if match:
            return int(match.group(1))
    return 0


def find_libllvm() -> str | None:
    """The newest LLVM shared library on this machine that Dr.Jit can use, or None.

    Examples
    --------
    >>> from plugins.path_traced.mitsuba_env import find_libllvm
    >>> path = find_libllvm()
    >>> path is None or "LLVM" in path
    True
    """
    best: dict[str, tuple[int, str]] = {}
    for pattern in _LLVM_GLOBS:
        for path in glob.glob(pattern):
            if not os.path.isfile(path):
                continue
            real = os.path.realpath(path)
            major = max(_llvm_major(path), _llvm_major(real))
            if real not in best or major > best[real][0]:
                best[real] = (major, path)
    # An unversioned name (libLLVM.so, libLLVM.dylib) ranks just below the oldest usable versioned one.
    usable = [
        (major or MIN_LLVM_MAJOR - 0.5, path) for major, path in best.values() if major == 0 or major >= MIN_LLVM_MAJOR
    ]
    if not usable:
        return None
    return max(usable)[1]


def configure_llvm() -> str | None:
    """Set ``DRJIT_LIBLLVM_PATH`` (when not already set to an existing file); return the path in use."""
    current = os.environ.get("DRJIT_LIBLLVM_PATH")
    if current and os.path.isfile(current):
        return current
    found = find_libllvm()
    if found is not None:
        os.environ["DRJIT_LIBLLVM_PATH"] = found
    return found


def mitsuba(preferred: tuple[str, ...] = JIT_VARIANTS) -> tuple[Any, str]:
    """Import Mitsuba, set the first working variant of ``preferred`` (else ``scalar_rgb``), return (module, variant).

    The choice is made once per process; later calls re-set the same variant
    in case other code switched it.
    """
    global _chosen
    with _lock:
        configure_llvm()
        try:
            import mitsuba as mi
        except ImportError as error:  # pragma: no cover - depends on the installation
            from sss_core.plugins import SSSInputError

            raise SSSInputError(
                "The path-traced reference needs Mitsuba 3; install it with `pip install 'sss-explorer[reference]'` "
                f"(import failed: {error})."
            ) from error
        if _chosen is None:
            available = set(mi.variants())
            for variant in (*preferred, SCALAR_VARIANT):
                if variant not in available:
                    continue
                try:
                    mi.set_variant(variant)
                    if not variant.startswith("scalar"):
                        # A JIT variant fails only when its backend is first used.
                        float(sum(mi.Float([1.0, 2.0]).numpy()))
                except (ImportError, RuntimeError, TypeError):
                    continue
                _chosen = variant
                break
            else:  # pragma: no cover - Mitsuba always ships scalar_rgb
                raise RuntimeError(f"No usable Mitsuba variant among {sorted(available)}.")
        if mi.variant() != _chosen:
            mi.set_variant(_chosen)
        return mi, _chosen
