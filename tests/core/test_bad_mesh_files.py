"""Corrupt mesh files are refused in one sentence, never "repaired" into another solid.

A small corpus of bad files, written by each test into ``tmp_path`` (real
files, read by the real pymeshlab): one test per class of damage, and the
whole corpus once more through the ``sss`` command.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest

from sss_core.commands.cli import main
from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import check_and_repair, load_mesh

from ..refusals import assert_one_sentence_refusal

TETRA_VERTICES = ["0 0 0", "1 0 0", "0 1 0", "0 0 1"]
TETRA_FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def obj(vertices: list[str], faces: list[tuple[int, ...]]) -> str:
    """OBJ text; faces are 0-based here and written 1-based, as OBJ counts (negative ones as given)."""
    return "".join(f"v {v}\n" for v in vertices) + "".join(
        "f " + " ".join(str(i + 1 if i >= 0 else i) for i in face) + "\n" for face in faces)


def ascii_ply(vertices: list[str], faces: list[tuple[int, ...]], *, n_vertices: int | None = None) -> str:
    header = (f"ply\nformat ascii 1.0\nelement vertex {len(vertices) if n_vertices is None else n_vertices}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    return header + "".join(f"{v}\n" for v in vertices) + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)


def binary_ply(vertices: list[tuple[float, float, float]], faces: list[tuple[int, ...]], *,
               n_vertices: int | None = None) -> bytes:
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices) if n_vertices is None else n_vertices}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    return header + body


def write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(content, str):
        path.write_text(content)
    else:
        path.write_bytes(content)
    return path


def refused(path: Path | str, match: str, *, shown: str | None = None) -> str:
    """The sentence that refuses ``path``: it matches ``match`` and names the file (``shown``: as it prints)."""
    with pytest.raises(SSSInputError, match=match) as caught:
        check_and_repair(load_mesh(path))
    return assert_one_sentence_refusal(str(caught.value), names=Path(path).stem if shown is None else shown)


def test_a_good_tetrahedron_loads_from_every_text_form(tmp_path):
    """The corpus's writers make valid files: only the damage below makes them bad."""
    for path in (write(tmp_path, "t.obj", obj(TETRA_VERTICES, TETRA_FACES)),
                 write(tmp_path, "t.ply", ascii_ply(TETRA_VERTICES, TETRA_FACES)),
                 write(tmp_path, "b.ply", binary_ply([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], TETRA_FACES))):
        mesh = check_and_repair(load_mesh(path))
        assert mesh.vertices.shape == (4, 3) and mesh.faces.shape == (4, 3)
        assert mesh.volume() == pytest.approx(1 / 6)


@pytest.mark.parametrize("bad", ["nan", "NaN", "-nan", "inf", "-Infinity"])
@pytest.mark.parametrize("form", ["obj", "ply"])
def test_a_non_finite_vertex_is_refused_not_dropped(tmp_path, bad, form):
    vertices = [*TETRA_VERTICES[:3], f"0 0 {bad}"]
    text = obj(vertices, TETRA_FACES) if form == "obj" else ascii_ply(vertices, TETRA_FACES)
    refused(write(tmp_path, f"bad.{form}", text), "not finite numbers")


def test_a_non_finite_vertex_in_a_binary_ply_is_refused(tmp_path):
    data = binary_ply([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, float("nan"))], TETRA_FACES)
    refused(write(tmp_path, "bad.ply", data), "declares 4 vertices and 4 triangles, but only 3")


@pytest.mark.parametrize("index", [4, 99, 2**31 - 1])
def test_a_face_index_out_of_range_is_refused(tmp_path, index):
    faces = [*TETRA_FACES[:3], (1, 2, index)]
    refused(write(tmp_path, "bad.obj", obj(TETRA_VERTICES, faces)), f"names vertex {index + 1}, but the file has 4")
    refused(write(tmp_path, "bad.ply", ascii_ply(TETRA_VERTICES, faces)), "bad vertex index in face")
    vertices = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    refused(write(tmp_path, "bin.ply", binary_ply(vertices, faces)), "could not be read|bad vertex index")


def test_a_negative_face_index_is_refused(tmp_path):
    # OBJ counts negative indices back from the last vertex: -9 of 4 names nothing; 0 is never a vertex in OBJ.
    refused(write(tmp_path, "bad.obj", obj(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, -9)])), "names vertex -9")
    zero = obj(TETRA_VERTICES, TETRA_FACES[:3]) + "f 2 3 0\n"
    refused(write(tmp_path, "zero.obj", zero), "names vertex 0")
    refused(write(tmp_path, "bad.ply", ascii_ply(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, -1)])),
            "bad vertex index in face")


def test_a_face_index_that_is_not_a_number_is_refused(tmp_path):
    text = obj(TETRA_VERTICES, TETRA_FACES[:3]) + "f 2 3 x\n"
    refused(write(tmp_path, "bad.obj", text), "not a whole number")


@pytest.mark.parametrize(
    ("vertices", "faces"),
    [
        (["0 0 0", "1 0 0", "2 0 0"], [(0, 1, 2), (0, 2, 1)]),  # every vertex on a line
        (["0 0 0", "1 0 0", "0 1 0"], [(0, 1, 2), (0, 2, 1)]),  # two faces folded onto each other
        (["0 0 0", "1 0 0", "0 1 0", "1 1 0"], [(0, 1, 2), (1, 3, 2), (0, 2, 1), (1, 2, 3)]),  # a flat pillow
    ],
)
def test_a_degenerate_mesh_that_encloses_no_volume_is_refused(tmp_path, vertices, faces):
    refused(write(tmp_path, "flat.obj", obj(vertices, faces)), "encloses no volume")


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("empty.obj", "", "is empty"),
        ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "holds no triangles"),
        ("points.ply", ascii_ply(TETRA_VERTICES, []), "holds no triangles"),
        ("empty.ply", "", "is empty"),
        ("empty.stl", "", "is empty"),
        ("header.ply", "ply\nformat ascii 1.0\nend_header\n", "holds no triangles|could not be read"),
        ("header.off", "OFF\n0 0 0\n", "holds no triangles|could not be read"),
    ],
)
def test_an_empty_mesh_is_refused(tmp_path, name, content, match):
    refused(write(tmp_path, name, content), match)


@pytest.mark.parametrize("count", [4_000_000_000, 2**63 - 1, 10**30])
@pytest.mark.parametrize("form", ["binary", "ascii"])
def test_a_ply_header_claiming_more_than_the_file_holds_is_refused_before_reading(tmp_path, count, form):
    vertices = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    content = (binary_ply(vertices, TETRA_FACES, n_vertices=count) if form == "binary"
               else ascii_ply(TETRA_VERTICES, TETRA_FACES, n_vertices=count))
    refused(write(tmp_path, "huge.ply", content), f"declares {count} vertices .* more than its .* bytes can hold")


def test_a_truncated_ply_is_refused(tmp_path):
    data = binary_ply([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], TETRA_FACES)
    refused(write(tmp_path, "cut.ply", data[:-30]), "more than its .* bytes can hold")


def test_an_off_header_claiming_more_than_the_file_holds_is_refused(tmp_path):
    text = "OFF\n4000000000 4 0\n" + "".join(f"{v}\n" for v in TETRA_VERTICES)
    refused(write(tmp_path, "huge.off", text), "declares 4000000000 vertices")


@pytest.mark.parametrize(("suffix", "says"), [
    (".ply", "is not a PLY mesh: it has no PLY header; fix or re-export it"),
    # 3000 bytes of noise: the STL's triangle count is whatever its bytes 80-83 hold (the garbage is fixed).
    (".stl", r"declares \d+ triangles \(\d+ bytes\), but has 3000 bytes; it is truncated or damaged"),
    (".obj", "could not be read as a mesh: no vertex found; fix or re-export it"),
    (".off", "could not be read as a mesh: invalid file; fix or re-export it"),
])
def test_binary_garbage_is_refused_in_one_sentence(tmp_path, suffix, says):
    garbage = bytes((i * 7919 + 13) % 256 for i in range(3000))
    refused(write(tmp_path, "garbage" + suffix, garbage), says)


def test_pymeshlab_messages_become_one_sentence(tmp_path):
    """pymeshlab says "Unable to open file ... Error details: Bad vertex index in face" over five lines."""
    message = refused(write(tmp_path, "bad.ply", ascii_ply(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, 9)])),
                      "could not be read as a mesh: bad vertex index in face")
    assert "Error details" not in message and "Unable to open" not in message


def test_a_non_utf8_file_name_loads_and_its_name_prints(tmp_path):
    name = os.fsdecode(b"caf\xe9.obj")  # Latin-1 bytes: not valid UTF-8, so the str holds a surrogate
    path = write(tmp_path, name, obj(TETRA_VERTICES, TETRA_FACES))
    mesh = load_mesh(path)
    assert mesh.faces.shape == (4, 3)
    mesh.name.encode("utf-8")  # printable and writable to JSON: the bad byte became U+FFFD
    bad = write(tmp_path, os.fsdecode(b"d\xe9j\xe0.obj"), obj(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, 7)]))
    message = refused(bad, "names vertex 8", shown="d\ufffdj\ufffd.obj")  # the bad bytes print as U+FFFD
    message.encode("utf-8")


def test_a_folder_given_as_a_mesh_is_refused(tmp_path):
    folder = tmp_path / "frames.ply"
    folder.mkdir()
    refused(folder, "is a folder, not a mesh file")


BAD_FILES = {
    "nan.obj": obj([*TETRA_VERTICES[:3], "0 0 nan"], TETRA_FACES),
    "range.obj": obj(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, 5)]),
    "huge.ply": ascii_ply(TETRA_VERTICES, TETRA_FACES, n_vertices=4_000_000_000),
    "flat.obj": obj(["0 0 0", "1 0 0", "2 0 0"], [(0, 1, 2), (0, 2, 1)]),
    "garbage.stl": bytes(range(256)) * 4,
    "empty.obj": "",
    "range.ply": ascii_ply(TETRA_VERTICES, [*TETRA_FACES[:3], (1, 2, 9)]),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_the_sss_command_refuses_each_bad_file_in_one_line(tmp_path, name, capsys):
    path = write(tmp_path, name, BAD_FILES[name])
    code = main(["render", "--model", str(path), "--resolution", "12", "--json", str(tmp_path / "stats.json")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("sss: ")
    assert_one_sentence_refusal(err, names=Path(name).stem)
    assert not (tmp_path / "stats.json").exists()


def binary_stl(triangles: list[list[tuple[float, float, float]]], *, count: int | None = None) -> bytes:
    data = b"\0" * 80 + struct.pack("<I", len(triangles) if count is None else count)
    for corners in triangles:
        data += struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *(c for corner in corners for c in corner)) + b"\0\0"
    return data


def tetra_triangles() -> list[list[tuple[float, float, float]]]:
    points = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    return [[points[i] for i in face] for face in TETRA_FACES]


def ascii_stl(triangles: list[list[tuple[float, float, float]]]) -> str:
    facets = "".join("facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in corners)
                     + "endloop\nendfacet\n" for corners in triangles)
    return f"solid t\n{facets}endsolid t\n"


def test_stl_files_good_truncated_claiming_or_non_finite(tmp_path):
    for path in (write(tmp_path, "t.stl", binary_stl(tetra_triangles())), write(tmp_path, "a.stl", ascii_stl(tetra_triangles()))):
        assert check_and_repair(load_mesh(path)).volume() == pytest.approx(1 / 6)
    refused(write(tmp_path, "cut.stl", binary_stl(tetra_triangles())[:-20]), "declares 4 triangles .* but has")
    refused(write(tmp_path, "claims.stl", binary_stl(tetra_triangles(), count=4_000_000_000)),
            "declares 4000000000 triangles")
    bad = tetra_triangles()
    bad[3][2] = (0.0, float("nan"), 1.0)
    refused(write(tmp_path, "nan.stl", binary_stl(bad)), "not finite numbers")
    refused(write(tmp_path, "nan_ascii.stl", ascii_stl(bad)), "not finite numbers")


@pytest.mark.parametrize(("line", "match"), [("element vertex -4", "negative count"),
                                             ("element vertex four", "not a number"),
                                             ("element vertex 5", "declares 5 vertices .* more than its")])
def test_a_ply_header_with_a_bad_count_is_refused(tmp_path, line, match):
    text = ascii_ply(TETRA_VERTICES, TETRA_FACES).replace("element vertex 4", line)
    refused(write(tmp_path, "bad.ply", text), match)


@pytest.mark.parametrize("corner", ["{i}", "{i}/{i}", "{i}//{i}", "{i}/{i}/{i}"])
def test_obj_corner_forms_are_read_and_their_vertex_index_checked(tmp_path, corner):
    def faces(bad: int | None) -> str:
        rows = [list(face) for face in TETRA_FACES]
        if bad is not None:
            rows[-1][-1] = bad
        return "".join("f " + " ".join(corner.format(i=i + 1) for i in face) + "\n" for face in rows)

    head = "".join(f"v {v}\n" for v in TETRA_VERTICES) + "vt 0 0\n" * 4 + "vn 0 0 1\n" * 4
    assert load_mesh(write(tmp_path, "good.obj", head + faces(None))).faces.shape == (4, 3)
    refused(write(tmp_path, "bad.obj", head + faces(6)), "names vertex 7, but the file has 4")


def test_obj_quads_count_two_triangles_and_relative_indices_resolve(tmp_path):
    cube = ["0 0 0", "1 0 0", "1 1 0", "0 1 0", "0 0 1", "1 0 1", "1 1 1", "0 1 1"]
    quads = ["1 4 3 2", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8"]
    text = "".join(f"v {v}\n" for v in cube) + "".join(f"f {q}\n" for q in quads)
    assert check_and_repair(load_mesh(write(tmp_path, "cube.obj", text))).volume() == pytest.approx(1.0)
    relative = text.replace("f 4 1 5 8", "f -5 -8 -4 -1")  # the same face, counted back from the last vertex
    assert check_and_repair(load_mesh(write(tmp_path, "relative.obj", relative))).volume() == pytest.approx(1.0)
    early = "v 0 0 0\nf -1 -2 -3\n" + text  # relative indices before enough vertices are defined
    refused(write(tmp_path, "early.obj", early), "names vertex -2, .* 1 of them before this face")
