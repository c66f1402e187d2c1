"""Which backend runs a scene, and the Warp device the ``gpu`` backend uses.

``cpu``
    The numba stages; always available, the default.
``gpu``
    The Warp stages (:mod:`sss_core.backends.gpu.stages`) on the first CUDA device.
    Without one it is refused in one sentence, unless ``SSS_WARP_DEVICE``
    names another Warp device: ``SSS_WARP_DEVICE=cpu`` runs the very same
    Warp kernels on Warp's CPU device, which is how the test suite checks
    them on machines with no GPU (slowly: Warp's CPU device runs a kernel's
    threads one after another).
``auto``
    ``gpu`` when Warp imports and a CUDA device exists, else ``cpu``;
    ``SSS_WARP_DEVICE`` does not change it, so ``auto`` never picks the slow
    CPU device.

Warp is imported on first use only: the ``cpu`` backend never loads it.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Iterator
from typing import Any, Literal

from sss_core.errors import SSSInputError

Backend = Literal["cpu", "gpu", "auto"]
BACKENDS: tuple[str, ...] = ("cpu", "gpu", "auto")
#: Environment variable naming the Warp device of the ``gpu`` backend (``cpu``, ``cuda:0``, ...); a test/dev override.
DEVICE_VARIABLE = "SSS_WARP_DEVICE"


def check_backend(backend: object) -> str:
    """``backend`` if it names one; otherwise one sentence saying which do.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import check_backend
    >>> check_backend("auto")
    'auto'
    """
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise SSSInputError(f"The backend must be cpu, gpu or auto; got {backend!r}.")
    return backend


@contextlib.contextmanager
def _quiet_file_descriptors() -> Iterator[None]:
    """Silence stdout and stderr at the file-descriptor level: Warp's CUDA probe writes there from C."""
    saved = []
    try:
        with open(os.devnull, "w") as null:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(null.fileno(), fd)
                except OSError:
                    pass
            yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


@functools.cache
def warp_module() -> Any:
    """The initialised ``warp`` module, quiet; None when Warp is not installed or does not start."""
    try:
        import warp as wp
    except ImportError:
        return None
    wp.config.log_level = wp.LOG_WARNING
    try:
        with _quiet_file_descriptors():
            wp.init()
    except Exception:  # a broken install: the gpu backend is then unavailable, not a crash
        return None
    return wp


def cuda_device_count() -> int:
    """CUDA devices Warp sees; 0 without Warp or a driver.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import cuda_device_count
    >>> cuda_device_count() >= 0
    True
    """
    wp = warp_module()
    return 0 if wp is None else int(wp.get_cuda_device_count())


def resolve_backend(backend: str) -> str:
    """``cpu`` or ``gpu``: what ``backend`` runs on this machine; one sentence when ``gpu`` cannot run.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import resolve_backend
    >>> resolve_backend("cpu")
    'cpu'
    """
    check_backend(backend)
    if backend == "cpu":
        return "cpu"
    if backend == "auto":
        return "gpu" if cuda_device_count() > 0 else "cpu"
    warp_device()  # refuses in one sentence
    return "gpu"


def warp_device(name: Any = None) -> Any:
    """The Warp device ``name`` (``"cpu"``, ``"cuda:0"``); by default the ``gpu`` backend's.

    That is ``SSS_WARP_DEVICE`` if set, else the first CUDA device; without
    one (or without Warp) one sentence says so.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import warp_device
    >>> str(warp_device("cpu"))
    'cpu'
    """
    wp = warp_module()
    if wp is None:
        raise SSSInputError(
            "The gpu backend needs NVIDIA Warp, which is not installed; install the gpu extra "
            "(pip install -e '.[gpu]') or use --backend cpu."
        )
    if name is not None and not isinstance(name, str):
        return wp.get_device(name)  # already a device
    wanted = (os.environ.get(DEVICE_VARIABLE, "") if name is None else name).strip()
    if wanted:
        try:
            return wp.get_device(wanted)
        except Exception:
            names = ", ".join(str(d) for d in wp.get_devices())
            what = f"{DEVICE_VARIABLE}={wanted!r}" if name is None else repr(wanted)
            raise SSSInputError(f"{what} is not a Warp device on this machine; the devices are {names}.") from None
    if wp.get_cuda_device_count() == 0:
        raise SSSInputError(
            "The gpu backend needs an NVIDIA GPU with a working CUDA driver and this machine has none; "
            "use --backend cpu or auto."
        )
    return wp.get_device("cuda:0")
