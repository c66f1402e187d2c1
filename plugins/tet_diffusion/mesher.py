"""The tetrahedral mesh of a scene's surface: decimate with pymeshlab, tetrahedralize with fTetWild, cache on disk.

fTetWild (through pytetwild) is robust to any closed surface but slow on
dense scans: about 10 minutes for the 56k-face bunny at its defaults on a
2-core machine, a few seconds after a quadric decimation to about 5k faces
with a looser stopping energy. Diffusion is smooth on the scale of the
transport length (millimetres for marble), so the coarser surface costs
little accuracy. The result is stored in the project's cache
(:mod:`sss_core.cache`, kind ``tets``), keyed by a hash of the mesh arrays,
every setting and the pytetwild version, so a second run with the same object
reads it back in milliseconds; a damaged entry is removed and rebuilt.

fTetWild runs in a child process (``ftetwild_worker.py``) that dies with its
parent: killing ``sss compare`` (SIGTERM, SIGINT, even SIGKILL on Linux)
leaves no fTetWild behind.

The same surface and settings give the same tetrahedral mesh, bit for bit, in
every fresh run: the child fixes the seed of fTetWild's triangle order and
runs it on one thread (see ``ftetwild_worker.py``; ``info["repeatable"]``
says whether that could be done here). Processes that mesh the same surface
at once all use the first mesh stored in the cache (its first-writer-wins
rule, :func:`sss_core.cache.write_npz`), repeatable or not.
"""

from __future__ import annotations

import importlib.metadata
import os
import subprocess as child_processes
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plugins.tet_diffusion import ftetwild_worker
from plugins.tet_diffusion.fem import TetMesh, tet_mesh_from_arrays
from sss_core.plugins import Mesh, ProgressCallback, SSSInputError, cache, no_progress

CACHE_FORMAT = 2  # 2: the triangle order's seed fixed and one thread (repeatable meshes)


@dataclass(frozen=True)
class TetSettings:
    """How to build the tetrahedral mesh.

    Parameters
    ----------
    target_faces : int, default: 5000
        Faces to decimate the surface to before tetrahedralizing (0: no decimation).
    edge_length_fac : float, default: 0.03
        Ideal tetrahedron edge length as a fraction of the bounding-box diagonal.
    stop_energy : float, default: 100.0
        fTetWild stops optimizing when the AMIPS energy falls below this; its
        default, 10, is several times slower for little gain here.
    epsilon : float, default: 1e-3
        Envelope: how far the tetrahedral boundary may be from the surface,
        as a fraction of the bounding-box diagonal.
    """

    target_faces: int = 5000
    edge_length_fac: float = 0.03
    stop_energy: float = 100.0
    epsilon: float = 1e-3

    def __post_init__(self) -> None:
        if not isinstance(self.target_faces, (int, np.integer)) or (0 < self.target_faces < 100) or self.target_faces < 0:
            raise SSSInputError(f"target_faces must be 0 (no decimation) or at least 100; got {self.target_faces}.")
        if not 1e-3 <= self.edge_length_fac <= 0.5:
            raise SSSInputError(f"edge_length_fac must be 0.001 to 0.5 of the bounding-box diagonal; got {self.edge_length_fac}.")
        if not 3.0 < self.stop_energy <= 1e6:
            raise SSSInputError(f"stop_energy must be above 3 (the energy of a perfect tetrahedron); got {self.stop_energy}.")
        if not 1e-5 <= self.epsilon <= 0.1:
            raise SSSInputError(f"epsilon must be 1e-5 to 0.1 of the bounding-box diagonal; got {self.epsilon}.")


CACHE_KIND = "tets"
#: The arrays of a cache entry and their dimensions (None: any).
ENTRY: dict[str, int | None] = {"vertices": 2, "tets": 2, "surface_faces": None, "repeatable": None}
WORKER = Path(__file__).with_name("ftetwild_worker.py")


def cache_dir() -> Path:
    """The folder holding cached tetrahedral meshes (not created here): ``tets`` in :func:`sss_core.cache.cache_root`."""
    return cache.cache_folder(CACHE_KIND)


def cache_key(mesh: Mesh, settings: TetSettings) -> str:
    """A hex digest of the surface arrays, the settings and the mesher's version."""
    try:
        version = importlib.metadata.version("pytetwild")
    except importlib.metadata.PackageNotFoundError:
        version = "?"
    return cache.cache_key(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64),
                           asdict(settings), f"pytetwild {version} format {CACHE_FORMAT}",
                           f"seed {ftetwild_worker.SEED} threads {ftetwild_worker.THREADS}")


def _check_entry(arrays: dict[str, NDArray[Any]]) -> None:
    """A stored tetrahedral mesh must be a valid one (``tet_mesh_from_arrays`` refuses bad shapes and indices)."""
    tet_mesh_from_arrays(arrays["vertices"], arrays["tets"])
    if arrays["surface_faces"].size != 1 or arrays["repeatable"].size != 1:
        raise ValueError("its surface_faces or repeatable is not one value")


def decimate(mesh: Mesh, target_faces: int) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """Quadric edge-collapse decimation with pymeshlab, keeping the topology and the normals' orientation."""
    import pymeshlab

    faces = mesh.faces.astype(np.int32)
    if target_faces == 0 or len(faces) <= target_faces:
        return mesh.vertices.astype(np.float64), faces
    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.vertices, face_matrix=faces))
    meshset.meshing_decimation_quadric_edge_collapse(
        targetfacenum=int(target_faces), preservenormal=True, preservetopology=True, planarquadric=True
    )
    current = meshset.current_mesh()
    return current.vertex_matrix().astype(np.float64), current.face_matrix().astype(np.int32)


def tetrahedralize(
    mesh: Mesh,
    settings: TetSettings | None = None,
    *,
    use_cache: bool = True,
    subprocess: bool = True,
    progress: ProgressCallback | None = None,
) -> tuple[TetMesh, dict[str, Any]]:
    """The tetrahedral mesh of a closed surface, from the disk cache when it is there.

    Parameters
    ----------
    mesh : Mesh
        The closed surface in mm.
    settings : TetSettings, optional
    use_cache : bool, default: True
        Read and write the disk cache.
    subprocess : bool, default: True
        Run fTetWild in a child process. It holds the GIL for its whole run,
        so in-process it would freeze every other Python thread (a GUI, the
        progress reports); in a child the caller's threads keep running and
        progress ticks every half second. Falls back to in-process where a
        child cannot be started.
    progress : callable, optional
        ``progress(fraction, message)``. fTetWild reports nothing itself, so
        while it runs the fraction creeps up with the elapsed time.

    Returns
    -------
    tet_mesh : TetMesh
    info : dict
        ``cache_hit``, ``cache_path``, ``surface_faces`` (after decimation),
        ``repeatable`` (the same input gives this mesh bit for bit in any fresh
        run), ``cache_write`` after a build (``stored``; ``kept`` when another
        process stored its mesh first, which is then the one returned; ``off``),
        ``timings_ms`` of ``decimate``, ``tetrahedralize`` or ``cache_read``.
    """
    settings = settings or TetSettings()
    report = progress or no_progress
    key = cache_key(mesh, settings)
    timings: dict[str, float] = {}
    found: cache.CacheRead | None = None
    if use_cache:
        start = time.perf_counter()
        found = cache.read_npz(CACHE_KIND, key, required=ENTRY, check=_check_entry)
        if found.arrays is not None:
            tet_mesh = tet_mesh_from_arrays(found.arrays["vertices"], found.arrays["tets"])
            timings["cache_read"] = (time.perf_counter() - start) * 1000.0
            report(1.0, f"tetrahedral mesh read from the cache ({tet_mesh.n_tets} tets)")
            return tet_mesh, {"cache_hit": True, "cache": "hit", "cache_path": str(found.path),
                              "surface_faces": int(found.arrays["surface_faces"]),
                              "repeatable": bool(found.arrays["repeatable"]), "timings_ms": timings}
    report(0.0, f"decimating {len(mesh.faces)} faces to {settings.target_faces or len(mesh.faces)}")
    start = time.perf_counter()
    vertices, faces = decimate(mesh, settings.target_faces)
    timings["decimate"] = (time.perf_counter() - start) * 1000.0
    report(0.1, f"tetrahedralizing {len(faces)} faces with fTetWild")
    start = time.perf_counter()
    tet_vertices, tets, repeatable = _run_ftetwild(vertices, faces, settings, subprocess=subprocess, report=report)
    timings["tetrahedralize"] = (time.perf_counter() - start) * 1000.0
    if len(tets) == 0:
        raise SSSInputError(
            f"fTetWild made no tetrahedra from '{mesh.name}'; the surface may be open or flat, so repair it first."
        )
    tet_mesh = tet_mesh_from_arrays(tet_vertices, tets)
    cache_path: Path | None = None
    info: dict[str, Any] = {"cache_hit": False, "cache": "off" if found is None else found.status,
                            "surface_faces": int(len(faces)), "repeatable": repeatable}
    if use_cache:
        stored = cache.write_npz(CACHE_KIND, key, {"vertices": tet_mesh.vertices, "tets": tet_mesh.tets.astype(np.int32),
                                                   "surface_faces": np.int64(len(faces)),
                                                   "repeatable": np.bool_(repeatable)},
                                 required=ENTRY, check=_check_entry)
        cache_path = stored.path
        info["cache_write"] = stored.status
        if stored.status == "kept":
            # Another process stored its mesh of this surface first: use that one, as every process will.
            tet_mesh = tet_mesh_from_arrays(stored.arrays["vertices"], stored.arrays["tets"])
            info["repeatable"] = bool(stored.arrays["repeatable"])
    report(1.0, f"tetrahedral mesh built ({tet_mesh.n_tets} tets)")
    info.update(cache_path=str(cache_path) if cache_path is not None else None, timings_ms=timings)
    if found is not None and found.status == "damaged":
        info["cache_damaged"] = found.reason  # it was removed and has just been rebuilt
    return tet_mesh, info


Meshed = tuple[NDArray[np.float64], NDArray[np.int32], bool]


def _ftetwild(vertices: NDArray[np.float64], faces: NDArray[np.int32], settings: TetSettings) -> Meshed:
    """fTetWild in this process (repeatable only for the process's first meshing)."""
    tet_vertices, tets, repeatable = ftetwild_worker.tetrahedralize(
        vertices, faces, edge_length_fac=settings.edge_length_fac, stop_energy=settings.stop_energy,
        epsilon=settings.epsilon)
    return np.asarray(tet_vertices, dtype=np.float64), np.asarray(tets, dtype=np.int32), bool(repeatable)


def _run_ftetwild(vertices: NDArray[np.float64], faces: NDArray[np.int32], settings: TetSettings, *,
                  subprocess: bool, report: ProgressCallback) -> Meshed:
    if not subprocess:
        return _ftetwild(vertices, faces, settings)
    with tempfile.TemporaryDirectory(prefix="sss-ftetwild-") as scratch:
        source, target = os.path.join(scratch, "surface.npz"), os.path.join(scratch, "tets.npz")
        np.savez(source, vertices=vertices, faces=faces, edge_length_fac=settings.edge_length_fac,
                 stop_energy=settings.stop_energy, epsilon=settings.epsilon)
        log_path = os.path.join(scratch, "stderr.txt")
        with open(log_path, "wb") as log:
            try:
                # The working folder is the scratch one: fTetWild writes a debugging file (__tracked_surface.stl)
                # there. Its messages go to a file, not a pipe, which a chatty run could fill and stall on.
                child = child_processes.Popen([sys.executable, str(WORKER), str(os.getpid()), source, target],
                                              cwd=scratch, stdin=child_processes.DEVNULL, stdout=log, stderr=log)
            except OSError:
                return _ftetwild(vertices, faces, settings)  # no child can be started here: run in this process
            try:
                _wait_for(child, len(faces), report)
            finally:
                _stop(child)  # whatever ends the wait (a crash, Cancelled, KeyboardInterrupt, SystemExit): no orphan
        if child.returncode != 0 or not os.path.isfile(target):
            with open(log_path, "rb") as log_file:
                lines = [line.strip() for line in log_file.read().decode(errors="replace").splitlines() if line.strip()]
            raise RuntimeError(f"fTetWild's child process failed (exit code {child.returncode}"
                               + (f": {lines[-1]}" if lines else "") + ")")
        with np.load(target, allow_pickle=False) as result:
            return (np.asarray(result["vertices"], dtype=np.float64), np.asarray(result["tets"], dtype=np.int32),
                    bool(result["repeatable"]))


def _wait_for(child: child_processes.Popen[bytes], n_faces: int, report: ProgressCallback) -> None:
    """Wait for the child, reporting progress every half second (a cancelled comparison stops in ``report``)."""
    # A rough expectation (about 1.5 ms per input face on two cores) only shapes the progress curve.
    expected_s = max(2.0, 1.5e-3 * n_faces)
    start = time.perf_counter()
    while True:
        try:
            child.wait(timeout=0.5)
            return
        except child_processes.TimeoutExpired:
            elapsed = time.perf_counter() - start
            report(0.1 + 0.85 * (1.0 - np.exp(-elapsed / expected_s)),
                   f"tetrahedralizing {n_faces} faces with fTetWild ({elapsed:.0f} s)")


def _stop(child: child_processes.Popen[bytes]) -> None:
    """End the child if it still runs: terminate, then kill; always reap it."""
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(timeout=2.0)
        except child_processes.TimeoutExpired:
            child.kill()
            child.wait()
