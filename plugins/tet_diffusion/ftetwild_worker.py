"""fTetWild in a child process: ``python ftetwild_worker.py PARENT_PID INPUT.npz OUTPUT.npz``.

Run as a plain script by :mod:`plugins.tet_diffusion.mesher` (not imported as
part of the package, so the child needs only numpy and pytetwild). It reads the
surface and settings from ``INPUT.npz``, writes ``vertices`` and ``tets`` to
``OUTPUT.npz`` and exits 0.

It must never outlive the process that started it: on Linux it asks the kernel
for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``), which covers a parent
killed by SIGKILL too, and it exits at once if the parent is already gone.
Elsewhere the parent's own clean-up (kill the child in a ``finally``) is what
stops it. (Linux sends that signal when the parent *thread* that started the
child ends; the mesher waits for the child on that very thread, so it cannot
end first.)
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Have the kernel kill this process when its parent goes (Linux); exit now if it has already gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the request above took effect
        os._exit(1)


def main(argv: list[str]) -> int:
    parent_pid, source, target = int(argv[0]), argv[1], argv[2]
    die_with_parent(parent_pid)
    import numpy as np
    import pytetwild

    with np.load(source, allow_pickle=False) as inputs:
        vertices, faces = inputs["vertices"], inputs["faces"]
        edge_length_fac, stop_energy, epsilon = (float(inputs[k]) for k in ("edge_length_fac", "stop_energy", "epsilon"))
    tet_vertices, tets = pytetwild.tetrahedralize(  # type: ignore[attr-defined]
        vertices, faces, edge_length_fac=edge_length_fac,
        stop_energy=stop_energy, epsilon=epsilon, quiet=True)
    partial = target + ".part.npz"
    np.savez(partial, vertices=np.asarray(tet_vertices, dtype=np.float64), tets=np.asarray(tets, dtype=np.int32))
    os.replace(partial, target)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
