"""What a mesh file declares, checked against its size before it is read and against what pymeshlab read after.

pymeshlab reads every common format, but it quietly drops what it cannot
use: a vertex whose coordinate is NaN or infinite (and every face that uses
it), an OBJ face naming a vertex the file does not have. The result is a
different solid, "repaired" without a word. So a file is checked twice:

- before reading, its header's counts against its size (a PLY header that
  claims billions of vertices would otherwise make pymeshlab try to allocate
  them), and an OBJ's face indices against its vertex count;
- after reading, pymeshlab's vertex and face counts against the ones the
  file declares: anything missing is refused, naming what is wrong.

pymeshlab's own messages span several lines; :func:`pymeshlab_reason`
keeps their one informative line for our sentence.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from sss_core.errors import SSSInputError

#: Bytes of each PLY scalar type.
_PLY_SIZES = {
    "char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
    "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8,
}
#: A PLY header is a few hundred bytes; one that does not end within this many is not a PLY header.
_MAX_HEADER_BYTES = 1 << 16
_NON_FINITE = re.compile(rb"(?<![A-Za-z_])[-+]?(?:nan|inf(?:inity)?)(?![A-Za-z_])", re.IGNORECASE)


@dataclass(frozen=True)
class DeclaredCounts:
    """How many vertices a file declares, and the least number of triangles its faces make."""

    vertices: int
    triangles: int


def display_path(path: str) -> str:
    """The path as text that can always be printed and written: undecodable bytes become U+FFFD.

    Examples
    --------
    >>> from sss_core.geometry.mesh_files import display_path
    >>> display_path("caf\\udce9.obj")
    'caf\\ufffd.obj'
    """
    return os.fsencode(path).decode("utf-8", errors="replace")


def pymeshlab_reason(error: BaseException) -> str:
    """pymeshlab's multi-line message as one short clause (its ``Error details`` line when it has one).

    Examples
    --------
    >>> from sss_core.geometry.mesh_files import pymeshlab_reason
    >>> message = 'Unable to open file: a.ply\\nError encountered while loading file:\\n"a.ply"\\n\\nError details: Header not found'
    >>> pymeshlab_reason(RuntimeError(message))
    'header not found'
    """
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    # Drop the lines that only repeat which file it was (the sentence names it already).
    informative = [line for line in lines if not line.startswith(("Unable to open file", "Error encountered while"))
                   and not (line.startswith('"') and line.endswith('"'))]
    details = [line for line in lines if line.startswith("Error details:")]
    reason = (details or informative or lines or [""])[0]
    reason = re.sub(r"^Error details:\s*", "", reason)
    reason = " ".join(reason.split()).rstrip(".")
    return (reason[:1].lower() + reason[1:]) if reason else type(error).__name__


def declared_counts(path: str, size: int) -> DeclaredCounts | None:
    """The counts a PLY, OFF, OBJ or STL file declares, refusing a header that its size cannot hold.

    Examples
    --------
    >>> import os, pathlib, tempfile
    >>> from sss_core.geometry.mesh_files import declared_counts
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "quad.obj"
    >>> _ = path.write_text("v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\nf 1 2 3 4\\n")
    >>> declared_counts(str(path), os.path.getsize(path))
    DeclaredCounts(vertices=4, triangles=2)
    """
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".ply":
        return _ply_counts(path, size)
    if suffix == ".off":
        return _off_counts(path, size)
    if suffix == ".obj":
        return _obj_counts(path)
    if suffix == ".stl":
        return _stl_counts(path, size)
    return None


def check_read_counts(name: str, declared: DeclaredCounts | None, vertices: int, triangles: int, path: str) -> None:
    """Refuse a file of which pymeshlab read fewer vertices or triangles than the file declares.

    Examples
    --------
    >>> from sss_core.geometry.mesh_files import DeclaredCounts, check_read_counts
    >>> check_read_counts("a.ply", DeclaredCounts(4, 4), 3, 1, "a.ply")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The mesh file 'a.ply' declares 4 vertices and 4 triangles, but only 3 and 1 of them could be read (damaged or non-finite data); fix or re-export it.
    """
    if declared is None:
        return
    short_vertices = vertices < declared.vertices
    if not (short_vertices or triangles < declared.triangles):
        return
    if _has_non_finite_number(path):
        raise SSSInputError(
            f"The mesh file '{name}' has vertex coordinates that are not finite numbers (NaN or infinity); "
            "fix or re-export it."
        )
    raise SSSInputError(
        f"The mesh file '{name}' declares {declared.vertices} vertices and {declared.triangles} triangles, but only "
        f"{vertices} and {triangles} of them could be read (damaged or non-finite data); fix or re-export it."
    )


def _has_non_finite_number(path: str) -> bool:
    """A text mesh file that spells a NaN or an infinity (binary files are not searched: any byte may look so)."""
    try:
        with open(path, "rb") as stream:
            data = stream.read()
    except OSError:
        return False
    if data.startswith(b"ply") and b"format ascii" not in data[:_MAX_HEADER_BYTES]:
        return False
    if path.lower().endswith(".stl") and not data.lstrip().startswith(b"solid"):
        return False  # binary STL: checked value by value before reading (_stl_counts)
    return _NON_FINITE.search(data) is not None


def _damaged(name: str, what: str) -> SSSInputError:
    return SSSInputError(f"The mesh file '{name}' {what}; it is truncated or damaged, so fix or re-export it.")


def _ply_counts(path: str, size: int) -> DeclaredCounts:
    name = display_path(path)
    with open(path, "rb") as stream:
        head = stream.read(_MAX_HEADER_BYTES)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        raise SSSInputError(f"The file '{name}' is not a PLY mesh: it has no PLY header; fix or re-export it.")
    header_bytes = end + len(b"end_header") + 1
    try:
        lines = head[:end].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise SSSInputError(f"The PLY header of '{name}' is not plain text; fix or re-export the file.") from None
    binary = any(line.startswith("format binary") for line in lines)
    # Per element: its name, count, and the least bytes one of its records takes in binary and in text.
    elements: list[tuple[str, int, int, int]] = []
    for line in lines:
        words = line.split()
        if not words:
            continue
        if words[0] == "element" and len(words) == 3:
            try:
                count = int(words[2])
            except ValueError:
                raise SSSInputError(f"The PLY header of '{name}' has an element count that is not a number "
                                    f"('{line}'); fix or re-export the file.") from None
            if count < 0:
                raise _damaged(name, f"declares a negative count ('{line}')")
            elements.append((words[1], count, 0, 0))
        elif words[0] == "property" and elements:
            element, count, binary_bytes, text_bytes = elements[-1]
            if words[1] == "list" and len(words) >= 5:
                # A face lists at least three indices; any other list may be empty.
                least = 3 if element == "face" else 0
                binary_bytes += _PLY_SIZES.get(words[2], 1) + least * _PLY_SIZES.get(words[3], 1)
                text_bytes += 2 * (1 + least)  # the length and each index: a digit and a separator at least
            else:
                binary_bytes += _PLY_SIZES.get(words[1], 1)
                text_bytes += 2
            elements[-1] = (element, count, binary_bytes, text_bytes)
    counts = {element: count for element, count, _, _ in elements}
    least_bytes = sum(count * (binary_bytes if binary else text_bytes) for _, count, binary_bytes, text_bytes in elements)
    if header_bytes + least_bytes > size:
        raise _damaged(name, f"declares {counts.get('vertex', 0)} vertices and {counts.get('face', 0)} faces, more "
                             f"than its {size} bytes can hold")
    return DeclaredCounts(counts.get("vertex", 0), counts.get("face", 0))


def _off_counts(path: str, size: int) -> DeclaredCounts | None:
    name = display_path(path)
    with open(path, "rb") as stream:
        head = stream.read(4096)
    words = re.sub(rb"#[^\n]*", b"", head).split()
    if not words or not words[0].endswith(b"OFF") or words[0].startswith(b"C") or len(words) < 3:
        return None  # a variant (COFF, binary OFF, ...) pymeshlab reads on its own
    try:
        vertices, faces = int(words[1]), int(words[2])
    except ValueError:
        raise SSSInputError(f"The OFF header of '{name}' has counts that are not numbers; fix or re-export it.") from None
    if vertices < 0 or faces < 0:
        raise _damaged(name, "declares a negative count")
    if 6 * vertices + 8 * faces > size:  # "x y z\n" and "3 a b c\n": two bytes a value at least
        raise _damaged(name, f"declares {vertices} vertices and {faces} faces, more than its {size} bytes can hold")
    return DeclaredCounts(vertices, faces)


def _obj_counts(path: str) -> DeclaredCounts:
    """Vertex count and triangles of an OBJ, refusing a face index that names no vertex (OBJ counts from 1).

    The indices are checked in one pass over all faces (the bunny's 56k in some tens of ms); only a file with a
    bad or a relative (negative) index is walked line by line, to name the face and to resolve relative indices
    against the vertices defined before it.
    """
    with open(path, "rb") as stream:
        data = stream.read()
    if b"\n " in data or b"\n\t" in data:  # indented lines: only a pattern finds every vertex line
        vertices = len(re.findall(rb"^[ \t]*v[ \t]", data, re.M))
    else:
        vertices = data.count(b"\nv ") + data.count(b"\nv\t") + int(data.startswith((b"v ", b"v\t")))
    faces = re.findall(rb"^[ \t]*f[ \t]+([^\r\n#]*)", data, re.M)
    joined = b" ".join(faces)
    tokens = joined.split()
    if b"/" in joined:  # v/vt/vn corners: the vertex index is the first
        fields = len(faces[0].split()[0].replace(b"/", b" ").split()) if faces and faces[0].split() else 1
        spread = joined.replace(b"/", b" ").split()
        if len(spread) == fields * len(tokens) and len(faces[-1].split()[-1].replace(b"/", b" ").split()) == fields:
            tokens = spread[::fields]  # every corner has the same fields (the usual file): one pass
        else:
            tokens = [corner.split(b"/", 1)[0] for corner in tokens]
    triangles = len(tokens) - 2 * len(faces)
    if len(tokens) != 3 * len(faces):  # polygons: each face of k corners makes k - 2 triangles
        triangles = sum(max(0, len(face.split()) - 2) for face in faces)
    try:
        indices = list(map(int, tokens))
    except ValueError:
        indices = None
    if indices is not None and (not indices or (min(indices) >= 1 and max(indices) <= vertices)):
        return DeclaredCounts(vertices, triangles)
    _check_obj_faces(path, data, vertices)
    return DeclaredCounts(vertices, triangles)


def _check_obj_faces(path: str, data: bytes, total: int) -> None:
    """Walk the vertex and face lines in order and refuse the first face index that names no vertex."""
    name = display_path(path)
    defined, face_number = 0, 0
    for match in re.finditer(rb"^[ \t]*(v|f)[ \t]+([^\r\n#]*)", data, re.M):
        if match.group(1) == b"v":
            defined += 1
            continue
        face_number += 1
        for corner in match.group(2).split():
            text = corner.split(b"/", 1)[0]
            try:
                index = int(text)
            except ValueError:
                raise SSSInputError(f"Face {face_number} of the mesh file '{name}' has a vertex index that is not a "
                                    f"whole number ({text.decode('ascii', 'replace')!r}); fix or re-export it.") from None
            # A negative index counts back from the last vertex defined so far; 0 is never a vertex.
            if index == 0 or index > total or (index < 0 and -index > defined):
                raise SSSInputError(
                    f"Face {face_number} of the mesh file '{name}' names vertex {index}, but the file has "
                    f"{total} vertices (numbered 1 to {total}"
                    + (f", {defined} of them before this face" if index < 0 else "") + "); fix or re-export it."
                )


def _stl_counts(path: str, size: int) -> DeclaredCounts:
    """The triangles of an STL: a binary one's header count must match its size, and its corners be finite."""
    import numpy as np

    name = display_path(path)
    with open(path, "rb") as stream:
        data = stream.read()
    count = int.from_bytes(data[80:84], "little") if size >= 84 else -1
    if count >= 0 and size == 84 + 50 * count:  # binary: 80-byte header, count, 50 bytes a triangle
        record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", 9), ("attribute", "<u2")])
        corners = np.frombuffer(data, dtype=record, count=count, offset=84)["corners"]
        if not np.isfinite(corners).all():
            raise SSSInputError(f"The mesh file '{name}' has vertex coordinates that are not finite numbers "
                                "(NaN or infinity); fix or re-export it.")
        return DeclaredCounts(0, count)
    if data.lstrip()[:5].lower() == b"solid" and b"facet" in data[:4096].lower():
        return DeclaredCounts(0, len(re.findall(rb"^\s*facet\s", data, re.M | re.I)))
    if count >= 0 and not data.lstrip()[:5].lower() == b"solid":
        raise _damaged(name, f"declares {count} triangles ({84 + 50 * count} bytes), but has {size} bytes")
    return DeclaredCounts(0, 0)
