"""The tetrahedral mesh of a scene's surface: decimate with pymeshlab, tetrahedralize with fTetWild, cache on disk.

fTetWild (through pytetwild) is robust to any closed surface but slow on
dense scans: about 10 minutes for the 56k-face bunny at its defaults on a
2-core machine, a few seconds after a quadric decimation to about 5k faces
with a looser stopping energy. Diffusion is smooth on the scale of the
transport length (millimetres for marble), so the coarser surface costs
little accuracy. The result is stored as ``.npz`` under the cache folder,
keyed by a hash of the mesh arrays, every setting and the pytetwild version,
so a second run with the same object reads it back in milliseconds.

The cache folder is ``$SSS_CACHE_DIR/tets`` when that variable is set, else
``~/.cache/sss-explorer/tets``.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plugins.tet_diffusion.fem import TetMesh, tet_mesh_from_arrays
from sss_core.errors import SSSInputError
from sss_core.mesh import Mesh
from sss_core.plugins import ProgressCallback
from sss_core.warnings import SSSWarning

CACHE_FORMAT = 1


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


def cache_dir() -> Path:
    """The folder holding cached tetrahedral meshes (not created here)."""
    base = os.environ.get("SSS_CACHE_DIR")
    root = Path(base) if base else Path.home() / ".cache" / "sss-explorer"
    return root / "tets"


def cache_key(mesh: Mesh, settings: TetSettings) -> str:
    """A hex digest of the surface arrays, the settings and the mesher's version."""
    try:
        version = importlib.metadata.version("pytetwild")
    except importlib.metadata.PackageNotFoundError:
        version = "?"
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    digest.update(repr(sorted(asdict(settings).items())).encode())
    digest.update(f"pytetwild {version} format {CACHE_FORMAT}".encode())
    return digest.hexdigest()[:32]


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
        ``timings_ms`` of ``decimate``, ``tetrahedralize`` or ``cache_read``.
    """
    settings = settings or TetSettings()
    report = progress or (lambda fraction, message: None)
    key = cache_key(mesh, settings)
    path = cache_dir() / f"{key}.npz"
    timings: dict[str, float] = {}
    if use_cache and path.is_file():
        start = time.perf_counter()
        try:
            with np.load(path) as stored:
                tet_mesh = tet_mesh_from_arrays(stored["vertices"], stored["tets"])
                surface_faces = int(stored["surface_faces"])
        except (OSError, KeyError, ValueError, SSSInputError):
            pass  # a damaged cache entry is rebuilt below
        else:
            timings["cache_read"] = (time.perf_counter() - start) * 1000.0
            report(1.0, f"tetrahedral mesh read from the cache ({tet_mesh.n_tets} tets)")
            return tet_mesh, {"cache_hit": True, "cache_path": str(path), "surface_faces": surface_faces,
                              "timings_ms": timings}
    report(0.0, f"decimating {len(mesh.faces)} faces to {settings.target_faces or len(mesh.faces)}")
    start = time.perf_counter()
    vertices, faces = decimate(mesh, settings.target_faces)
    timings["decimate"] = (time.perf_counter() - start) * 1000.0
    report(0.1, f"tetrahedralizing {len(faces)} faces with fTetWild")
    start = time.perf_counter()
    tet_vertices, tets = _run_ftetwild(vertices, faces, settings, subprocess=subprocess, report=report)
    timings["tetrahedralize"] = (time.perf_counter() - start) * 1000.0
    if len(tets) == 0:
        raise SSSInputError(
            f"fTetWild made no tetrahedra from '{mesh.name}'; the surface may be open or flat, so repair it first."
        )
    tet_mesh = tet_mesh_from_arrays(tet_vertices, tets)
    if use_cache:
        _write_atomically(path, tet_mesh, len(faces))
    report(1.0, f"tetrahedral mesh built ({tet_mesh.n_tets} tets)")
    return tet_mesh, {"cache_hit": False, "cache_path": str(path) if use_cache else None,
                      "surface_faces": int(len(faces)), "timings_ms": timings}


def _ftetwild(vertices: NDArray[np.float64], faces: NDArray[np.int32],
              settings: TetSettings) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    import pytetwild

    tet_vertices, tets = pytetwild.tetrahedralize(  # type: ignore[attr-defined]
        vertices, faces, edge_length_fac=settings.edge_length_fac, stop_energy=settings.stop_energy,
        epsilon=settings.epsilon, quiet=True,
    )
    return np.asarray(tet_vertices, dtype=np.float64), np.asarray(tets, dtype=np.int32)


def _ftetwild_in_scratch(vertices: NDArray[np.float64], faces: NDArray[np.int32],
                         settings: TetSettings) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """fTetWild in a child process whose working folder is a scratch one.

    fTetWild writes a debugging file (``__tracked_surface.stl``) into the working folder; a child
    process may change its own without touching the caller's.
    """
    import os
    import tempfile

    with tempfile.TemporaryDirectory(prefix="sss-ftetwild-") as scratch:
        os.chdir(scratch)
        return _ftetwild(vertices, faces, settings)


def _run_ftetwild(vertices: NDArray[np.float64], faces: NDArray[np.int32], settings: TetSettings, *,
                  subprocess: bool, report: ProgressCallback) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    if not subprocess:
        return _ftetwild(vertices, faces, settings)
    import concurrent.futures
    import multiprocessing

    # A rough expectation (about 1.5 ms per input face on two cores) only shapes the progress curve.
    expected_s = max(2.0, 1.5e-3 * len(faces))
    try:
        # spawn, not fork: the parent may hold threads (Qt, OpenMP) that a forked child would inherit broken.
        executor = concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
    except (OSError, NotImplementedError):
        return _ftetwild(vertices, faces, settings)
    with executor:
        try:
            future = executor.submit(_ftetwild_in_scratch, vertices, faces, settings)
        except (OSError, RuntimeError):
            return _ftetwild(vertices, faces, settings)
        start = time.perf_counter()
        while True:
            try:
                return future.result(timeout=0.5)
            except concurrent.futures.TimeoutError:
                elapsed = time.perf_counter() - start
                report(0.1 + 0.85 * (1.0 - np.exp(-elapsed / expected_s)),
                       f"tetrahedralizing {len(faces)} faces with fTetWild ({elapsed:.0f} s)")
            except concurrent.futures.process.BrokenProcessPool:
                # The child died (out of memory, a crash in fTetWild): try once in this process, which
                # raises a real error if it fails here too.
                return _ftetwild(vertices, faces, settings)


def _write_atomically(path: Path, tet_mesh: TetMesh, surface_faces: int) -> None:
    """Write through a temporary file and rename, so a reader never sees half a file."""
    temporary: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, vertices=tet_mesh.vertices, tets=tet_mesh.tets.astype(np.int32),
                     surface_faces=np.int64(surface_faces))
        os.replace(temporary, path)
    except OSError as error:
        # An unwritable cache only costs time on the next run, so say so and go on.
        warnings.warn(f"The tetrahedral mesh could not be cached at '{path}' ({error}); set SSS_CACHE_DIR to a "
                      "writable folder to reuse it.", SSSWarning, stacklevel=3)
        if temporary is not None and os.path.exists(temporary):
            os.remove(temporary)
