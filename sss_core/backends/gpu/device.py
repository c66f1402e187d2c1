"""Which backend runs a scene, and the numba-cuda that the ``gpu`` backend runs on.

``cpu``
    The numba stages; always available, the default.
``gpu``
    The numba-cuda stages (:mod:`sss_core.backends.gpu.stages`) on the current CUDA
    device (the first, or the one ``CUDA_VISIBLE_DEVICES`` leaves). Without
    one it is refused in one sentence, unless numba-cuda's simulator is on
    (``NUMBA_ENABLE_CUDASIM=1`` before numba is imported): the simulator runs
    the very same kernels in Python, one thread at a time, which is how the
    test suite checks them on machines with no GPU (slowly: tiny grids only).
``auto``
    ``gpu`` when numba-cuda imports and sees a real CUDA device, else
    ``cpu``; it never picks the simulator.

numba.cuda is imported on first use only: the ``cpu`` backend never loads it.
"""

from __future__ import annotations

import functools
from typing import Any, Literal

from sss_core.errors import SSSInputError

Backend = Literal["cpu", "gpu", "auto"]
BACKENDS: tuple[str, ...] = ("cpu", "gpu", "auto")
#: numba's own switch for its CUDA simulator, read when numba is first imported.
SIMULATOR_VARIABLE = "NUMBA_ENABLE_CUDASIM"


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


@functools.cache
def cuda_module() -> Any:
    """``numba.cuda``; None when numba-cuda is not installed or does not import."""
    try:
        from numba import cuda
    except Exception:  # a broken install: the gpu backend is then unavailable, not a crash
        return None
    return cuda


def simulated() -> bool:
    """True when numba-cuda runs its simulator instead of a GPU (``NUMBA_ENABLE_CUDASIM=1`` at numba's import).

    Examples
    --------
    >>> from sss_core.backends.gpu.device import simulated
    >>> isinstance(simulated(), bool)
    True
    """
    import numba

    return bool(getattr(numba.config, "ENABLE_CUDASIM", 0))


@functools.cache
def cuda_device_count() -> int:
    """Real CUDA devices numba-cuda sees; 0 without numba-cuda, a driver or a GPU, and under the simulator.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import cuda_device_count
    >>> cuda_device_count() >= 0
    True
    """
    cuda = cuda_module()
    if cuda is None or simulated():
        return 0
    try:
        return len(cuda.gpus) if cuda.is_available() else 0
    except Exception:  # a driver that fails to start counts as none
        return 0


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
    cuda_device()  # refuses in one sentence
    return "gpu"


def cuda_device() -> Any:
    """``numba.cuda`` ready for the ``gpu`` backend: a real device, or the simulator; else one sentence.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import cuda_device
    >>> cuda_device.__name__  # it refuses in one sentence on a machine with neither a GPU nor the simulator
    'cuda_device'
    """
    cuda = cuda_module()
    if cuda is None:
        raise SSSInputError(
            "The gpu backend needs numba-cuda, which is not installed; install the gpu extra "
            "(pip install -e '.[gpu]') or use --backend cpu."
        )
    if simulated():
        return cuda
    if cuda_device_count() == 0:
        raise SSSInputError(
            "The gpu backend needs an NVIDIA GPU with a working CUDA driver and this machine has none; "
            f"use --backend cpu or auto (or {SIMULATOR_VARIABLE}=1 to run its kernels on numba-cuda's slow simulator)."
        )
    return cuda


def device_name() -> str:
    """The GPU's name, or ``simulator``.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import device_name
    >>> isinstance(device_name(), str)
    True
    """
    if simulated():
        return "simulator"
    cuda = cuda_module()
    if cuda is None or cuda_device_count() == 0:
        return "none"
    name = cuda.get_current_device().name
    return name.decode() if isinstance(name, bytes) else str(name)


def threads_per_block(preferred: int = 256) -> int:
    """``preferred`` on a GPU; 32 under the simulator, whose every thread is a Python thread.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import threads_per_block
    >>> threads_per_block(256) in (32, 256)
    True
    """
    return min(int(preferred), 32) if simulated() else int(preferred)


def blocks_for(n: int, threads: int) -> int:
    """Blocks of ``threads`` that cover ``n`` items, at least one.

    Examples
    --------
    >>> from sss_core.backends.gpu.device import blocks_for
    >>> blocks_for(1000, 256), blocks_for(0, 256)
    (4, 1)
    """
    return max(-(-int(n) // int(threads)), 1)


def device_full(shape: tuple[int, ...] | int, value: float, dtype: Any) -> Any:
    """A new C-ordered device array of ``shape`` filled with ``value`` on the device, with no upload.

    (At R = 512 an upload of zeros for the seeds' accumulators would move
    1.6 GB over the bus on every light change.) Under the simulator, which
    spends about a millisecond per thread, it is filled on the host instead.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.backends.gpu.device import device_full
    >>> device_full((2, 3), -1, np.int32).copy_to_host().tolist()  # a GPU, or numba-cuda's simulator
    [[-1, -1, -1], [-1, -1, -1]]
    """
    import numpy as np

    cuda = cuda_device()
    if simulated():
        return cuda.to_device(np.full(shape, value, dtype=dtype))
    out = cuda.device_array(shape, dtype=dtype)
    flat = out.reshape(out.size)
    threads = threads_per_block()
    if out.size:
        from sss_core.backends.gpu.kernels import fill

        fill[blocks_for(out.size, threads), threads](flat, value)
    return out
