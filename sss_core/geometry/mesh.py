"""Triangle meshes: the in-memory type, loading, checking, repair and scaling.

A :class:`Mesh` is plain arrays (vertices in millimetres once scaled, faces as
vertex indices). Loading and repair go through pymeshlab, which reads every
format a user is likely to have (PLY, OBJ, STL, OFF, ...). pymeshlab is
optional: without it a mesh made from arrays that is already closed and
oriented (every procedural model) still passes :func:`check_and_repair`, and
loading a file or repairing says in one sentence what to install.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh_files import check_read_counts, declared_counts, display_path, pymeshlab_reason

# pymeshlab is imported with this module when it is installed, not lazily inside the functions that use it:
# first imported on a worker thread (the GUI's engine) it corrupts the heap at interpreter exit
# ("malloc_consolidate(): unaligned fastbin chunk"); imported on the main thread, as modules normally are, it
# does not. It is optional all the same: the built-in procedural models are closed and oriented, so they need
# neither loading nor repair, and the pipeline runs on them without it (:func:`require_pymeshlab` says what to install).
try:
    import pymeshlab
except ImportError as _error:  # not installed, or installed without its shared libraries
    pymeshlab = None
    _PYMESHLAB_MISSING: str | None = str(_error) or "it is not installed"
else:
    _PYMESHLAB_MISSING = None

T = TypeVar("T")

MESH_SUFFIXES = (".ply", ".obj", ".stl", ".off")
#: The longest side of a scaled mesh, mm: 1 µm to 1 km keeps every length, area and volume far from float limits.
MIN_SIZE_MM, MAX_SIZE_MM = 1e-3, 1e6


def require_pymeshlab(needed_for: str) -> Any:
    """The pymeshlab module, or one sentence saying that ``needed_for`` needs it and how to install it.

    Raises
    ------
    SSSInputError
        When pymeshlab could not be imported.

    Examples
    --------
    >>> from sss_core.geometry.mesh import require_pymeshlab
    >>> require_pymeshlab("Loading a mesh file").__name__
    'pymeshlab'
    """
    if pymeshlab is None:
        raise SSSInputError(
            f"{needed_for} needs pymeshlab, which could not be imported here ({_PYMESHLAB_MISSING}); install it "
            "with 'pip install pymeshlab', or use a built-in procedural model (sphere, box, slab, torus)."
        )
    return pymeshlab


@numba.njit(cache=True, nogil=True)
def _signed_volume(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> float:
    """Σ a · (b × c) / 6 over the faces (a, b, c): one pass, no (m, 3, 3) gather of corners."""
    total = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        bx, by, bz = vertices[b, 0], vertices[b, 1], vertices[b, 2]
        cx, cy, cz = vertices[c, 0], vertices[c, 1], vertices[c, 2]
        total += (vertices[a, 0] * (by * cz - bz * cy) + vertices[a, 1] * (bz * cx - bx * cz)
                  + vertices[a, 2] * (bx * cy - by * cx))
    return total / 6.0


@numba.njit(cache=True, nogil=True)
def _face_normals(vertices: NDArray[np.float64], faces: NDArray[np.int64], out: NDArray[np.float64]) -> None:
    """Unit (b − a) × (c − a) per face into ``out`` (0 where the face has no area), one pass."""
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1], vertices[b, 2] - vertices[a, 2]
        vx, vy, vz = vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1], vertices[c, 2] - vertices[a, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            out[f, 0], out[f, 1], out[f, 2] = nx / length, ny / length, nz / length
        else:
            out[f, 0], out[f, 1], out[f, 2] = 0.0, 0.0, 0.0


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh.

    Parameters
    ----------
    vertices : numpy.ndarray
        ``(n, 3)`` float64 vertex positions.
    faces : numpy.ndarray
        ``(m, 3)`` int64 vertex indices, counter-clockwise seen from outside.
    name : str, default: "mesh"
        A short name for titles and statistics.
    notes : tuple of str, default: ()
        What checking and repair did to the mesh, in sentences for people.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    name: str = "mesh"
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        # C-ordered once here (pymeshlab hands out Fortran-ordered arrays), so no kernel copies them per call:
        # the shadow map alone copied the bunny's faces and vertices four times per light change.
        object.__setattr__(self, "vertices", np.ascontiguousarray(self.vertices, dtype=np.float64))
        object.__setattr__(self, "faces", np.ascontiguousarray(self.faces, dtype=np.int64))

    def derived(self, name: str, compute: Callable[[Mesh], T]) -> T:
        """``compute(self)``, made once per mesh and kept under ``name``: a value derived from the arrays alone.

        A mesh's arrays are never changed in place (a deformed or repaired
        surface is a new Mesh), so what follows from them alone, read on every
        light change (face normals, the bounds, the shadow map's sphere), is
        worked out once. Cached arrays are returned read-only.

        Examples
        --------
        >>> from sss_core.geometry.models import load_box
        >>> box = load_box()
        >>> first = box.derived("vertex count", lambda mesh: len(mesh.vertices))
        >>> box.derived("vertex count", lambda mesh: -1) == first  # kept: not computed again
        True
        """
        cache: dict[str, Any] = self.__dict__.setdefault("_derived", {})
        if name not in cache:
            value = compute(self)
            for array in value if isinstance(value, tuple) else (value,):
                if isinstance(array, np.ndarray):
                    array.setflags(write=False)
            cache[name] = value
        result: T = cache[name]
        return result

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The lower and upper corners of the axis-aligned bounding box (read-only arrays)."""
        return self.derived("bounds", lambda mesh: (mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)))

    @property
    def longest_side(self) -> float:
        """The longest side of the bounding box."""
        lower, upper = self.bounds
        return float(np.max(upper - lower))

    def face_normals(self) -> NDArray[np.float64]:
        """Unit normals of the faces, ``(m, 3)``: (b − a) × (c − a) normalized, 0 for a face with no area.

        Computed once per mesh (every light change's shadow map reads them) and read-only.
        """

        def compute(mesh: Mesh) -> NDArray[np.float64]:
            normals = np.empty((len(mesh.faces), 3))
            _face_normals(mesh.vertices, mesh.faces, normals)
            return normals

        return self.derived("face normals", compute)

    def vertex_normals(self) -> NDArray[np.float64]:
        """Area-weighted unit vertex normals, ``(n, 3)``."""
        tri = self.vertices[self.faces]
        weighted = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals = np.zeros_like(self.vertices)
        for corner in range(3):
            np.add.at(normals, self.faces[:, corner], weighted)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)

    def volume(self) -> float:
        """Signed volume (positive for an outward-oriented closed mesh), in cubic units of the vertices."""
        return float(_signed_volume(np.ascontiguousarray(self.vertices, dtype=np.float64),
                                    np.ascontiguousarray(self.faces, dtype=np.int64)))

    def with_notes(self, *notes: str) -> Mesh:
        """The same mesh with sentences appended to :attr:`notes`."""
        return Mesh(self.vertices, self.faces, self.name, self.notes + tuple(notes))


def mesh_from_arrays(
    vertices: NDArray[np.floating] | list[list[float]],
    faces: NDArray[np.integer] | list[list[int]],
    *,
    name: str = "mesh",
) -> Mesh:
    """Make a :class:`Mesh` from array-likes, validating shapes and values.

    Examples
    --------
    >>> from sss_core.geometry.mesh import mesh_from_arrays
    >>> tetra = mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                          [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> round(tetra.volume(), 4)
    0.1667
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise SSSInputError(
            f"The mesh '{name}' must have (n, 3) vertices and (m, 3) triangle faces; "
            f"got vertices {v.shape} and faces {f.shape}."
        )
    if len(v) == 0 or len(f) == 0:
        raise SSSInputError(f"The mesh '{name}' is empty: it has no vertices or no faces.")
    if not np.all(np.isfinite(v)):
        raise SSSInputError(
            f"The mesh '{name}' has non-finite vertex coordinates (NaN or infinity); "
            "fix or re-export it."
        )
    if f.min() < 0 or f.max() >= len(v):
        raise SSSInputError(f"The mesh '{name}' has faces that name vertices it does not have.")
    return Mesh(v, f, name)


def _meshset_to_mesh(meshset: object, name: str) -> Mesh:
    current = meshset.current_mesh()  # type: ignore[attr-defined]
    return mesh_from_arrays(current.vertex_matrix(), current.face_matrix(), name=name)


def _mesh_to_meshset(mesh: Mesh) -> object:
    meshlab = require_pymeshlab(f"Repairing the mesh '{mesh.name}' (it is not closed and consistently oriented)")
    meshset = meshlab.MeshSet()
    meshset.add_mesh(meshlab.Mesh(vertex_matrix=mesh.vertices, face_matrix=mesh.faces.astype(np.int32)))
    return meshset


def load_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Read a triangle mesh file (PLY, OBJ, STL, OFF) with pymeshlab, refusing damaged data.

    The file's declared counts are checked against its size before reading
    and against what was read after (:mod:`sss_core.geometry.mesh_files`), so a NaN
    vertex or a face naming a missing vertex is refused instead of dropped.

    Raises
    ------
    SSSInputError
        When the file does not exist or is a folder, is not a mesh, is
        damaged, or holds no triangles.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from sss_core.geometry.mesh import load_mesh
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "bad.obj"
    >>> _ = path.write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 7\\n")
    >>> load_mesh(path)
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: Face 1 of the mesh file '...bad.obj' names vertex 7, but the file has 3 vertices (numbered 1 to 3); fix or re-export it.
    """
    path = os.fspath(path)
    shown = display_path(path)
    name = os.path.splitext(os.path.basename(shown))[0]
    if os.path.isdir(path):
        raise SSSInputError(f"'{shown}' is a folder, not a mesh file; give the path of a PLY, OBJ, STL or OFF file.")
    if not os.path.isfile(path):
        raise SSSInputError(f"The mesh file '{shown}' does not exist; give the path of a PLY, OBJ, STL or OFF file.")
    if not path.lower().endswith(MESH_SUFFIXES):
        raise SSSInputError(
            f"The file '{shown}' is not a mesh file this tool reads; use PLY, OBJ, STL or OFF."
        )
    if os.path.getsize(path) == 0:
        raise SSSInputError(f"The mesh file '{shown}' is empty (0 bytes); give a PLY, OBJ, STL or OFF file with triangles.")
    try:
        declared = declared_counts(path, os.path.getsize(path))
    except OSError as error:
        raise SSSInputError(f"The mesh file '{shown}' could not be read: {error.strerror or error}.") from None
    meshlab = require_pymeshlab(f"Loading the mesh file '{shown}'")
    try:
        with _readable_name(path) as readable:
            meshset = meshlab.MeshSet()
            meshset.load_new_mesh(readable)
    except meshlab.PyMeshLabException as error:
        raise SSSInputError(f"The file '{shown}' could not be read as a mesh: {pymeshlab_reason(error)}; fix or "
                            "re-export it.") from None
    except (ValueError, MemoryError, RuntimeError) as error:  # pymeshlab's allocation failures, among others
        raise SSSInputError(
            f"The file '{shown}' could not be read as a mesh ({pymeshlab_reason(error)}); it may be damaged."
        ) from None
    except OSError as error:
        raise SSSInputError(f"The mesh file '{shown}' could not be read: {error.strerror or error}.") from None
    current = meshset.current_mesh()
    if current.vertex_number() == 0 or current.face_number() == 0:
        raise SSSInputError(f"The mesh file '{shown}' holds no triangles; it may be a point cloud.")
    check_read_counts(shown, declared, current.vertex_number(), current.face_number(), path)
    return _meshset_to_mesh(meshset, name)


@contextlib.contextmanager
def _readable_name(path: str) -> Iterator[str]:
    """``path``, or a link to it under a plain name when its name is not valid UTF-8 (pymeshlab takes only text)."""
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        with tempfile.TemporaryDirectory(prefix="sss-mesh-") as folder:
            link = os.path.join(folder, "mesh" + os.path.splitext(path)[1].lower())
            os.symlink(os.path.abspath(path), link)
            yield link
        return
    yield path


@numba.njit(cache=True, nogil=True)
def _closed_and_oriented(faces: NDArray[np.int64], n_vertices: int) -> bool:
    """Every directed edge a→b occurs once and b→a occurs too; no face repeats a vertex.

    The directed edges are bucketed by their start vertex (a counting sort, so
    linear time), then each edge looks for its reverse among the few edges that
    leave its end vertex. With unique directed edges, every reverse present
    means each undirected edge has exactly two faces, traversed in opposite
    directions.
    """
    n_faces = faces.shape[0]
    first = np.zeros(n_vertices + 1, dtype=np.int64)
    for f in range(n_faces):
        for corner in range(3):
            a = faces[f, corner]
            b = faces[f, (corner + 1) % 3]
            if a == b or a < 0 or b < 0 or a >= n_vertices or b >= n_vertices:
                return False
            first[a + 1] += 1
    for v in range(n_vertices):
        first[v + 1] += first[v]
    fill = first[:-1].copy()
    # Vertex indices fit in 32 bits (the caller checks): half the memory traffic of the buckets.
    ends = np.empty(3 * n_faces, dtype=np.int32)
    for f in range(n_faces):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        ends[fill[a]] = b
        fill[a] += 1
        ends[fill[b]] = c
        fill[b] += 1
        ends[fill[c]] = a
        fill[c] += 1
    for a in range(n_vertices):
        lo, hi = first[a], first[a + 1]
        for e in range(lo, hi):
            b = ends[e]
            for other in range(e + 1, hi):
                if ends[other] == b:
                    return False  # a→b twice: more than two faces, or two with the same orientation
            # No early exit: a fixed short loop without an unpredictable branch is faster.
            found = False
            for back in range(first[b], first[b + 1]):
                found |= ends[back] == a
            if not found:
                return False  # an open edge, or neighbours that disagree on orientation
    return True


def is_closed_and_oriented(mesh: Mesh) -> bool:
    """True when every edge is shared by exactly two faces that traverse it in opposite directions.

    That is a closed, edge-manifold, coherently oriented surface: the fast path
    of :func:`check_and_repair`, which needs no repair then. Linear time in the
    number of faces (about 2 ms for the bunny's 56k faces).

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.mesh import is_closed_and_oriented, mesh_from_arrays
    >>> box = load_box()
    >>> is_closed_and_oriented(box), is_closed_and_oriented(mesh_from_arrays(box.vertices, box.faces[1:]))
    (True, False)
    """
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    if len(mesh.vertices) >= 2**31:
        raise SSSInputError(f"The mesh '{mesh.name}' has {len(mesh.vertices)} vertices, more than this tool handles.")
    return bool(_closed_and_oriented(faces, len(mesh.vertices)))


def _refuse_flat(mesh: Mesh) -> None:
    """A closed surface that encloses no volume (every vertex on a line or plane, or faces folded onto each other)."""
    side = mesh.longest_side
    if side <= 0 or abs(mesh.volume()) <= 1e-9 * side**3:
        raise SSSInputError(
            f"The mesh '{mesh.name}' encloses no volume (it is flat, or its faces lie on each other); "
            "a translucent solid needs a closed surface around a volume."
        )


def check_and_repair(mesh: Mesh) -> Mesh:
    """Make a mesh closed and consistently oriented, or refuse it.

    Duplicated vertices and faces, zero-area faces, unreferenced vertices and
    non-manifold edges are removed; small holes are closed; faces are oriented
    coherently and outwards. Every repair is recorded in :attr:`Mesh.notes`.

    Raises
    ------
    SSSInputError
        When the mesh still has open boundaries after repair, since a solid
        voxelization needs a closed surface, or encloses no volume.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.mesh import check_and_repair, mesh_from_arrays
    >>> box = load_box()
    >>> inside_out = mesh_from_arrays(box.vertices, box.faces[:, ::-1])
    >>> check_and_repair(inside_out).notes
    ('Flipped the faces so that their normals point outwards.',)
    """
    if is_closed_and_oriented(mesh):
        _refuse_flat(mesh)
        if mesh.volume() < 0:
            return Mesh(mesh.vertices, mesh.faces[:, ::-1].copy(), mesh.name,
                        mesh.notes + ("Flipped the faces so that their normals point outwards.",))
        return mesh
    meshset = _mesh_to_meshset(mesh)
    before = meshset.get_topological_measures()  # type: ignore[attr-defined]
    notes: list[str] = []
    watertight = before["boundary_edges"] == 0 and before["is_mesh_two_manifold"]
    if not watertight:
        n_faces = meshset.current_mesh().face_number()  # type: ignore[attr-defined]
        meshset.meshing_remove_duplicate_vertices()  # type: ignore[attr-defined]
        meshset.meshing_remove_duplicate_faces()  # type: ignore[attr-defined]
        meshset.meshing_remove_null_faces()  # type: ignore[attr-defined]
        meshset.meshing_remove_unreferenced_vertices()  # type: ignore[attr-defined]
        if meshset.get_topological_measures()["non_two_manifold_edges"] > 0:  # type: ignore[attr-defined]
            meshset.meshing_repair_non_manifold_edges()  # type: ignore[attr-defined]
            meshset.meshing_repair_non_manifold_vertices()  # type: ignore[attr-defined]
        for _ in range(2):
            try:
                meshset.meshing_close_holes(maxholesize=1000)  # type: ignore[attr-defined]
            except pymeshlab.PyMeshLabException:  # pymeshlab is there: _mesh_to_meshset needed it
                break
        meshset.meshing_remove_unreferenced_vertices()  # type: ignore[attr-defined]
        after = meshset.get_topological_measures()  # type: ignore[attr-defined]
        notes.append(
            f"Repaired the mesh: {before['boundary_edges']} open and {before['non_two_manifold_edges']} "
            f"non-manifold edges before, {after['boundary_edges']} and {after['non_two_manifold_edges']} after; "
            f"{n_faces} faces became {meshset.current_mesh().face_number()}."  # type: ignore[attr-defined]
        )
        if after["boundary_edges"] > 0:
            raise SSSInputError(
                f"The mesh '{mesh.name}' is not closed ({after['boundary_edges']} open edges remain after repair); "
                "a translucent solid needs a watertight surface, so close it in a mesh editor first."
            )
    try:
        meshset.meshing_re_orient_faces_coherently()  # type: ignore[attr-defined]
    except pymeshlab.PyMeshLabException:
        pass
    repaired = _meshset_to_mesh(meshset, mesh.name)
    _refuse_flat(repaired)
    if repaired.volume() < 0:
        repaired = Mesh(repaired.vertices, repaired.faces[:, ::-1].copy(), repaired.name)
        notes.append("Flipped the faces so that their normals point outwards.")
    return Mesh(repaired.vertices, repaired.faces, mesh.name, mesh.notes + tuple(notes))


def scale_to_mm(
    mesh: Mesh, *, size_mm: float | None = 50.0, mm_per_unit: float | None = None
) -> Mesh:
    """Scale a mesh to millimetres and centre its bounding box on the origin.

    Parameters
    ----------
    mesh : Mesh
        The mesh in its file's units.
    size_mm : float, default: 50.0
        The longest bounding-box side after scaling; ignored when
        ``mm_per_unit`` is given.
    mm_per_unit : float, optional
        Millimetres per file unit (e.g. 1000 for a mesh in metres).

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> round(scale_to_mm(load_box(), size_mm=20.0).longest_side, 6)
    20.0
    """
    if mm_per_unit is not None:
        if not np.isfinite(mm_per_unit) or mm_per_unit <= 0:
            raise SSSInputError(f"mm_per_unit must be a positive number; got {mm_per_unit}.")
        factor = float(mm_per_unit)
    else:
        if size_mm is None or not np.isfinite(size_mm) or size_mm <= 0:
            raise SSSInputError(f"size_mm must be a positive number of millimetres; got {size_mm}.")
        longest = mesh.longest_side
        if longest <= 0:
            raise SSSInputError(f"The mesh '{mesh.name}' is flat or a single point; it has no volume to render.")
        factor = float(size_mm) / longest
    size = mesh.longest_side * factor
    if not MIN_SIZE_MM <= size <= MAX_SIZE_MM:
        given = f"At {factor:g} mm per unit the mesh '{mesh.name}' would be" if mm_per_unit is not None else (
            f"A size of {size_mm:g} mm makes the mesh '{mesh.name}'")
        raise SSSInputError(
            f"{given} {size:.3g} mm across; choose a scale that makes it {MIN_SIZE_MM:g} to {MAX_SIZE_MM:g} mm."
        )
    lower, upper = mesh.bounds
    centre = (lower + upper) / 2.0
    return Mesh((mesh.vertices - centre) * factor, mesh.faces, mesh.name, mesh.notes)
