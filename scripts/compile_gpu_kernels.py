"""Compile every CUDA kernel of the gpu backend to PTX for one compute capability, with no GPU or driver.

numba-cuda's simulator runs the kernels as Python, so it cannot find what
only CUDA code generation rejects (an unsupported type, a numpy call with no
CUDA lowering). This compiles each kernel of :mod:`sss_core.backends.gpu.kernels` and
:mod:`sss_core.backends.gpu.seed_sum_kernels` for
the real target with NVVM and NVRTC alone::

    LD_LIBRARY_PATH=/path/to/nvrtc/lib:/usr/local/cuda/lib python scripts/compile_gpu_kernels.py [9.0]

It needs libnvvm (a CUDA toolkit) and libnvrtc (the nvidia-cuda-nvrtc wheel,
unpacked anywhere) and prints one line per kernel. numba-cuda asks the
current device for its compute capability while compiling a device function
that a kernel calls (the shared numba ones among them), so that one query is
answered with the capability asked for here. A developer check, not a test:
CI has no NVRTC.
"""

from __future__ import annotations

import os
import sys

os.environ["NUMBA_ENABLE_CUDASIM"] = "0"

import numba  # noqa: E402
import numba.cuda.dispatcher as _dispatcher  # noqa: E402
from numba import cuda, types  # noqa: E402

CC = tuple(int(part) for part in (sys.argv[1] if len(sys.argv) > 1 else "9.0").split("."))


class _Device:
    compute_capability = CC


_dispatcher.get_current_device = lambda: _Device()  # type: ignore[attr-defined]

from sss_core.backends.gpu import kernels, seed_sum_kernels  # noqa: E402

f8, i4, i8, u1, f4 = types.float64, types.int32, types.int64, types.uint8, types.float32


def arr(dtype: types.Type, ndim: int) -> types.Array:
    return types.Array(dtype, ndim, "C")


SIGNATURES = {
    "place_seeds": (arr(i4, 1), arr(f8, 2), i8, i8, i8, i8, i8, arr(f8, 2), arr(i4, 1)),
    "fill": (arr(f8, 1), f8),
    "mark_occupied_bricks": (arr(u1, 1), i8, i8, i8, i8, i8, arr(i4, 1)),
    "relax_active_bricks": (arr(i4, 1), i8, i8, arr(u1, 1), arr(f8, 2), i8, arr(i4, 2), arr(f8, 1), arr(i4, 1),
                            arr(i4, 2), i8, i8, i8, i8, i8, arr(f8, 2), arr(i4, 2), arr(i4, 1)),
    "mark_next_bricks": (arr(i4, 1), arr(i4, 1), i8, i8, i8, i8, arr(i4, 1), arr(i4, 1)),
    "clear_int": (arr(i4, 1),),
    "scan_faces": (arr(f8, 2), arr(i4, 2), arr(i4, 3)),
    "column_parity": (arr(i4, 3), arr(u1, 3)),
    "raster_faces": (arr(f8, 2), arr(f8, 1), arr(i4, 2), arr(u1, 1), i8, arr(f8, 2), arr(i4, 2)),
    "shade_shadow_map": (arr(i4, 2), arr(f8, 2), arr(f8, 2), i8, arr(f8, 1), arr(f8, 1), arr(f8, 1), arr(f8, 1), f8,
                         i8, arr(f4, 3), arr(f4, 2)),
    "bin_seed_hits": (arr(f4, 3), i8, arr(f8, 1), arr(u1, 3), arr(f8, 1), f8, arr(f8, 1), arr(i4, 1)),
    "gather_hit_voxels": (arr(i4, 1), arr(i4, 1), arr(i4, 1)),
    "gather_seed_sums": (arr(i4, 1), arr(f8, 1), arr(i4, 1), arr(f8, 1), arr(i4, 1)),
    "gather_corner_radiance": (arr(f8, 2), arr(i8, 1), arr(f8, 1), arr(f8, 2), arr(u1, 1)),
    "weighted_corners": (arr(f8, 2), arr(u1, 1), arr(i4, 2), arr(f8, 2), arr(f8, 2), arr(u1, 1)),
    "gather_reached": (arr(f8, 2), arr(i8, 1), arr(u1, 2)),
}
SEED_SUM_SIGNATURES = {
    "near_sum": (arr(i8, 2), arr(f8, 1), arr(i4, 3), arr(i8, 2), arr(f8, 2), arr(f8, 2)),
    "splat": (arr(f8, 2), arr(f8, 1), arr(f8, 3)),
    "blur_axis": (arr(f8, 3), arr(f8, 3), arr(f8, 1), i8),
    "accumulate": (arr(f8, 3), arr(f8, 1), arr(f8, 4)),
    "interpolate_points": (arr(f8, 4), arr(f8, 2), arr(f8, 2)),
    "interpolate_nodes": (arr(f8, 4), arr(f8, 4)),
}


def _kernels_of(module: object) -> set[str]:
    return {name for name in dir(module)
            if isinstance(getattr(module, name), numba.cuda.dispatcher.CUDADispatcher)
            and not getattr(module, name).targetoptions.get("device", False)}  # device functions: compiled in


def main() -> int:
    missing = (_kernels_of(kernels) - set(SIGNATURES)) | (_kernels_of(seed_sum_kernels) - set(SEED_SUM_SIGNATURES))
    failed = 0
    every = [(kernels, name, signature) for name, signature in SIGNATURES.items()]
    every += [(seed_sum_kernels, name, signature) for name, signature in SEED_SUM_SIGNATURES.items()]
    for module, name, signature in every:
        try:
            kernel = getattr(module, name)
            ptx, _ = cuda.compile_ptx(kernel.py_func, signature, cc=CC,
                                      launch_bounds=kernel.targetoptions.get("launch_bounds"))
            print(f"{name:24s} ok   {ptx.count(chr(10)):6d} lines of PTX")
        except Exception as error:  # report every kernel, then fail
            failed += 1
            print(f"{name:24s} FAIL {type(error).__name__}: {str(error).splitlines()[0][:200]}")
    for name in sorted(missing):
        print(f"{name:24s} FAIL no signature here for this kernel")
    return 1 if failed or missing else 0


if __name__ == "__main__":
    sys.exit(main())
