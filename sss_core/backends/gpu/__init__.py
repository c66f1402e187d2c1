"""The optional ``gpu`` backend: the pipeline's stages as NVIDIA Warp kernels (install the ``gpu`` extra).

:mod:`sss_core.backends.gpu.device` chooses the backend and the Warp device;
:mod:`sss_core.backends.gpu.kernels` holds every kernel; :mod:`sss_core.backends.gpu.solver`
the exact brick solver; :mod:`sss_core.backends.gpu.geometry` voxelization, the shadow
map, seeds and shading; :mod:`sss_core.backends.gpu.memory` what a grid needs on the
device. Only :mod:`~sss_core.backends.gpu.device` imports without Warp.
"""

from sss_core.backends.gpu.device import BACKENDS, Backend, check_backend, cuda_device_count, resolve_backend

__all__ = ["BACKENDS", "Backend", "check_backend", "cuda_device_count", "resolve_backend"]
