"""Mesh sequences from files: a folder of mesh frames, or a ParaView ``.pvd`` series.

A folder plays its PLY, OBJ, STL and OFF files in natural order of their names
(``frame_2`` before ``frame_10``). A ``.pvd`` file is a ParaView collection:
its ``DataSet`` entries give a ``timestep`` and a ``file`` (relative to the
``.pvd``'s folder); they play in order of timestep, and the parts of one
timestep are joined. Each entry is read with PyVista (any format it reads:
``.vtp``, ``.vtu``, ``.vtk``, ``.ply``, ``.stl``, ...), its surface extracted
and triangulated, so simulation output on volume cells works too.

Every frame must be a closed surface: coincident vertices are welded (STL and
per-cell output duplicate them) and the faces are oriented outwards, but holes
are not filled, since a frame that changes shape from a hole that is closed one
frame and open the next would flicker. A bad entry gives one sentence naming
the file.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import (
    MESH_SUFFIXES,
    Mesh,
    check_and_repair,
    is_closed_and_oriented,
    load_mesh,
    mesh_from_arrays,
)


def natural_key(name: str) -> tuple[tuple[int, int | str], ...]:
    """A sort key that orders the numbers inside names by value.

    Examples
    --------
    >>> from sss_core.geometry.sequence import natural_key
    >>> sorted(["frame_10.ply", "frame_2.ply", "frame_1.ply"], key=natural_key)
    ['frame_1.ply', 'frame_2.ply', 'frame_10.ply']
    """
    return tuple((0, int(part)) if part.isdigit() else (1, part.lower()) for part in re.split(r"(\d+)", name) if part)


@dataclass(frozen=True)
class SequenceFrame:
    """One frame of a sequence: its files (several parts of one timestep are joined) and its time."""

    files: tuple[Path, ...]
    timestep: float | None = None

    @property
    def label(self) -> str:
        """The frame's file name (the first part's)."""
        return self.files[0].name


def sequence_frames(path: str | os.PathLike[str]) -> list[SequenceFrame]:
    """The frames of a folder of meshes or a ``.pvd`` series, in playing order.

    Every file is checked to exist; none is read yet.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sss_core.geometry.sequence import sequence_frames
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("b10.stl", "b9.stl", "notes.txt"):
    ...     _ = (folder / name).write_text("")
    >>> [frame.label for frame in sequence_frames(folder)]
    ['b9.stl', 'b10.stl']
    """
    source = Path(path)
    if source.is_dir():
        files = sorted((f for f in source.iterdir() if f.is_file() and f.suffix.lower() in MESH_SUFFIXES),
                       key=lambda f: natural_key(f.name))
        if not files:
            raise SSSInputError(
                f"The folder '{source}' holds no mesh frames; put PLY, OBJ, STL or OFF files in it, one per frame."
            )
        return [SequenceFrame((f,)) for f in files]
    if source.suffix.lower() == ".pvd":
        return _pvd_frames(source)
    if not source.exists():
        raise SSSInputError(f"The sequence '{source}' does not exist; give a folder of mesh frames or a .pvd file.")
    raise SSSInputError(f"The sequence '{source}' is neither a folder of mesh frames nor a ParaView .pvd file.")


def _pvd_frames(source: Path) -> list[SequenceFrame]:
    if not source.is_file():
        raise SSSInputError(f"The series '{source}' does not exist; give the path of a ParaView .pvd file.")
    try:
        root = ElementTree.parse(source).getroot()
    except ElementTree.ParseError as error:
        raise SSSInputError(f"The series '{source}' is not valid XML ({error}); it should be a ParaView .pvd file.") from None
    datasets = root.findall("./Collection/DataSet")
    if root.tag != "VTKFile" or not datasets:
        raise SSSInputError(f"The series '{source}' has no Collection of DataSet entries; it is not a ParaView .pvd file.")
    by_time: dict[float, list[Path]] = {}
    for position, entry in enumerate(datasets):
        name = entry.get("file")
        if not name:
            raise SSSInputError(f"The DataSet entry {position + 1} of '{source}' has no file attribute.")
        try:
            timestep = float(entry.get("timestep", position))
        except ValueError:
            raise SSSInputError(
                f"The DataSet entry for '{name}' in '{source}' has a timestep that is not a number."
            ) from None
        file = (source.parent / name).resolve() if not os.path.isabs(name) else Path(name)
        if not file.is_file():
            raise SSSInputError(f"The file '{file}' that '{source.name}' lists does not exist.")
        by_time.setdefault(timestep, []).append(file)
    return [SequenceFrame(tuple(files), timestep) for timestep, files in sorted(by_time.items())]


def _read_with_pyvista(file: Path) -> Mesh:
    import pyvista as pv

    try:
        data = pv.read(file)
    except Exception as error:  # VTK's readers raise many types; each means the same to a person
        raise SSSInputError(f"The file '{file}' could not be read as a mesh ({str(error).strip() or type(error).__name__}).") from None
    if isinstance(data, pv.MultiBlock):
        data = data.combine()
    try:
        surface = data.extract_surface(pass_pointid=False, pass_cellid=False, algorithm=None)
    except TypeError:  # PyVista before 0.47 has one algorithm and no keyword for it
        surface = data.extract_surface(pass_pointid=False, pass_cellid=False)
    surface = surface.triangulate()
    if surface.n_cells == 0:
        raise SSSInputError(f"The file '{file}' holds no surface; a frame must be a closed mesh.")
    faces = np.asarray(surface.faces).reshape(-1, 4)[:, 1:]
    return mesh_from_arrays(np.asarray(surface.points, dtype=np.float64), faces, name=file.stem)


def _weld(mesh: Mesh) -> Mesh:
    unique, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[mesh.faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return Mesh(unique, faces[keep], mesh.name, mesh.notes)


def _open_edges(mesh: Mesh) -> int:
    edges = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))


def load_frame(frame: SequenceFrame) -> Mesh:
    """Read one frame, weld its coincident vertices and orient it outwards; refuse it when it is not closed.

    Raises
    ------
    SSSInputError
        Naming the file, when it cannot be read or is not a closed surface.
    """
    parts = []
    for file in frame.files:
        if file.suffix.lower() in MESH_SUFFIXES:
            parts.append(load_mesh(file))
        else:
            parts.append(_read_with_pyvista(file))
    offsets = np.cumsum([0] + [len(part.vertices) for part in parts[:-1]])
    mesh = Mesh(np.concatenate([part.vertices for part in parts]),
                np.concatenate([part.faces + offset for part, offset in zip(parts, offsets, strict=True)]),
                frame.files[0].stem)
    if not is_closed_and_oriented(mesh):
        mesh = _weld(mesh)
        open_edges = _open_edges(mesh)
        if open_edges:
            raise SSSInputError(
                f"The frame '{frame.files[0]}' is not a closed mesh ({open_edges} edges do not join exactly two "
                "faces); every frame of a sequence must be a watertight surface."
            )
    try:
        return check_and_repair(mesh)  # closed already: this only orients the faces outwards
    except SSSInputError as error:
        raise SSSInputError(f"The frame '{frame.files[0]}' is not usable: {error}") from None
