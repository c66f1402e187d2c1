"""The optional ``gpu`` backend: the pipeline's stages as numba-cuda kernels (install the ``gpu`` extra).

:mod:`sss_core.backends.gpu.device` chooses the backend and checks the device;
:mod:`sss_core.backends.gpu.kernels` holds every kernel; :mod:`sss_core.backends.gpu.solver`
the exact brick solver; :mod:`sss_core.backends.gpu.geometry` voxelization, the shadow
map, seeds and shading; :mod:`sss_core.backends.gpu.memory` what a grid needs on the
device. The kernels run on numba-cuda's simulator where there is no GPU
(``NUMBA_ENABLE_CUDASIM=1``), which is how the tests check them. Only
:mod:`~sss_core.backends.gpu.device` imports without numba-cuda.
"""

from sss_core.backends.gpu.device import BACKENDS, Backend, check_backend, cuda_device_count, resolve_backend

__all__ = ["BACKENDS", "Backend", "check_backend", "cuda_device_count", "resolve_backend"]
