"""The stage functions of a backend: :data:`sss_core.backends.stages.CPU_STAGES` or the numba-cuda ones of :mod:`sss_core.backends.gpu`."""

from __future__ import annotations

from sss_core.backends.stages import CPU_STAGES, Stages


def stages_for(backend: str) -> Stages:
    """The stages of a resolved backend, ``cpu`` or ``gpu`` (:func:`sss_core.backends.gpu.device.resolve_backend`).

    Examples
    --------
    >>> from sss_core.backends import stages_for
    >>> stages_for("cpu").name
    'cpu'
    """
    if backend == "gpu":
        from sss_core.backends.gpu.stages import GPU_STAGES  # numba.cuda is imported only when the gpu backend runs

        return GPU_STAGES
    return CPU_STAGES
