from __future__ import annotations

import math
import re

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import check_and_repair, load_mesh, mesh_from_arrays, scale_to_mm
from sss_core.geometry.models import BUILTIN_MODELS, LARGE_MODELS, find_large_model, load_box, load_model

from ..refusals import assert_one_sentence_refusal


@pytest.mark.parametrize("name", BUILTIN_MODELS)
def test_built_in_models_are_closed_and_outward(name):
    import pymeshlab

    mesh = load_model(name)
    assert mesh.volume() > 0
    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(mesh.vertices, mesh.faces.astype(np.int32)))
    topology = meshset.get_topological_measures()
    assert topology["boundary_edges"] == 0
    assert topology["is_mesh_two_manifold"]
    assert check_and_repair(mesh).notes == ()


def test_scale_to_mm_sets_the_longest_side_or_the_unit():
    box = load_box(size=(2.0, 1.0, 0.5))
    assert scale_to_mm(box, size_mm=50.0).longest_side == pytest.approx(50.0)
    assert scale_to_mm(box, mm_per_unit=1000.0).longest_side == pytest.approx(2000.0)
    with pytest.raises(SSSInputError, match="size_mm must be a positive"):
        scale_to_mm(box, size_mm=-1.0)
    with pytest.raises(SSSInputError, match="mm_per_unit must be a positive"):
        scale_to_mm(box, mm_per_unit=0.0)


def test_mesh_files_round_trip_through_pymeshlab(tmp_path):
    import pymeshlab

    box = load_box()
    for suffix in ("ply", "obj", "stl", "off"):
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(pymeshlab.Mesh(box.vertices, box.faces.astype(np.int32)))
        path = tmp_path / f"box.{suffix}"
        meshset.save_current_mesh(str(path))
        loaded = load_mesh(path)
        assert check_and_repair(loaded).volume() == pytest.approx(1.0, rel=1e-5)


def test_bad_mesh_files_give_one_sentence(tmp_path):
    with pytest.raises(SSSInputError, match="does not exist"):
        load_mesh(tmp_path / "missing.ply")
    text = tmp_path / "notes.txt"
    text.write_text("not a mesh")
    with pytest.raises(SSSInputError, match="not a mesh file"):
        load_mesh(text)
    broken = tmp_path / "broken.ply"
    broken.write_text("this is not a ply file\n")
    with pytest.raises(SSSInputError, match="is not a PLY mesh: it has no PLY header"):
        load_mesh(broken)
    with pytest.raises(SSSInputError, match="Unknown model"):
        load_model("teapot")


def test_arrays_are_validated():
    with pytest.raises(SSSInputError, match="non-finite"):
        mesh_from_arrays([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]])
    with pytest.raises(SSSInputError, match="empty"):
        mesh_from_arrays(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(SSSInputError, match="name vertices"):
        mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 5]])


def test_a_box_with_a_missing_face_is_repaired_and_says_so():
    box = load_box(divisions=2)
    keep = np.ones(len(box.faces), dtype=bool)
    keep[:2] = False  # open a hole of two triangles
    opened = mesh_from_arrays(box.vertices, box.faces[keep], name="open box")
    repaired = check_and_repair(opened)
    assert repaired.notes and "Repaired" in repaired.notes[0]
    assert repaired.volume() == pytest.approx(1.0, rel=1e-6)


def test_inside_out_meshes_are_flipped():
    box = load_box()
    inverted = mesh_from_arrays(box.vertices, box.faces[:, ::-1], name="inverted")
    fixed = check_and_repair(inverted)
    assert fixed.volume() == pytest.approx(1.0)


def test_a_surface_that_cannot_be_closed_is_refused():
    # A strip of triangles with a long open boundary: hole closing cannot make it a solid.
    n = 1500
    x = np.linspace(0, 10, n)
    vertices = np.concatenate([np.stack([x, np.zeros(n), np.zeros(n)], 1), np.stack([x, np.ones(n), np.zeros(n)], 1)])
    i = np.arange(n - 1)
    faces = np.concatenate([np.stack([i, i + 1, n + i], 1), np.stack([i + 1, n + i + 1, n + i], 1)])
    with pytest.raises(SSSInputError, match="not closed"):
        check_and_repair(mesh_from_arrays(vertices, faces, name="strip"))


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.data(name)) for name in LARGE_MODELS])
def test_large_models_load_when_present(name):
    mesh = load_model(name)
    assert len(mesh.faces) > 90_000
    assert check_and_repair(mesh) is mesh  # closed and outward as shipped: nothing to repair


@pytest.mark.data("dragon_raw_scan")
def test_the_raw_dragon_scan_is_checked_and_refused_in_one_sentence():
    """The scan as captured has holes no automatic repair should guess across: it is refused, never half-repaired.

    Repair removes its duplicate faces and non-manifold edges and closes the small holes, but 1,168 open edges
    remain (the scanner's unseen parts, measured with this call); a solid made up there would be a guess.
    """
    with pytest.raises(SSSInputError) as refused:
        check_and_repair(load_mesh(find_large_model("dragon_raw_scan")))
    sentence = assert_one_sentence_refusal(str(refused.value), names="'dragon_raw_scan'")
    assert re.search(r"is not closed \(\d+ open edges remain after repair\)", sentence), sentence
    assert "close it in a mesh editor" in sentence


def test_sphere_volume_is_close_to_analytic():
    assert load_model("sphere").volume() == pytest.approx(4 / 3 * math.pi, rel=0.01)


def _closed_and_oriented_by_sorting(faces, n_vertices):
    """The definition spelled out with numpy set operations: the oracle for the linear-time check."""
    start, end = faces.reshape(-1), faces[:, [1, 2, 0]].reshape(-1)
    directed = start * n_vertices + end
    unique = np.unique(directed)
    if len(unique) != len(directed) or np.any(start == end):
        return False
    return bool(np.all(np.isin(end * n_vertices + start, unique)))


def _broken_variants(faces):
    flipped_one = faces.copy()
    flipped_one[5] = flipped_one[5, ::-1]
    degenerate = faces.copy()
    degenerate[7, 1] = degenerate[7, 0]
    return {
        "as is": faces,
        "shuffled": faces[np.random.default_rng(0).permutation(len(faces))],
        "corners rotated": np.roll(faces, 1, axis=1),
        "all flipped": faces[:, ::-1],
        "a face missing": faces[1:],
        "one face flipped": flipped_one,
        "a face twice": np.concatenate([faces, faces[:1]]),
        "every face twice": np.concatenate([faces, faces]),
        "plus a reversed copy": np.concatenate([faces, faces[:, ::-1]]),
        "a repeated corner": degenerate,
    }


@pytest.mark.parametrize("name", ["box", "torus", "sphere"])
def test_closed_and_oriented_check_agrees_with_its_definition(name):
    from sss_core.geometry.mesh import is_closed_and_oriented

    mesh = load_model(name)
    answers = {}
    for variant, faces in _broken_variants(mesh.faces).items():
        faces = np.ascontiguousarray(faces)
        answers[variant] = is_closed_and_oriented(mesh_from_arrays(mesh.vertices, faces))
        assert answers[variant] == _closed_and_oriented_by_sorting(faces, len(mesh.vertices)), variant
    assert answers["as is"] and answers["shuffled"] and answers["all flipped"]
    assert not answers["a face missing"] and not answers["one face flipped"] and not answers["every face twice"]


def test_two_tetrahedra_sharing_only_an_edge_are_not_edge_manifold():
    from sss_core.geometry.mesh import is_closed_and_oriented

    tetra = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1]]
    # The second tetrahedron (0, 1, 4, 5) touches the first along edge 0-1 only: four faces meet there.
    second = np.array([[0, 4, 1], [0, 1, 5], [0, 5, 4], [1, 4, 5]])
    assert is_closed_and_oriented(mesh_from_arrays(vertices[:4], tetra))
    assert not is_closed_and_oriented(mesh_from_arrays(vertices, np.concatenate([tetra, second])))


def test_signed_volume_of_a_box_and_its_inverse():
    box = load_box(size=(2.0, 3.0, 0.5))
    assert box.volume() == pytest.approx(3.0, rel=1e-12)
    assert mesh_from_arrays(box.vertices, box.faces[:, ::-1]).volume() == pytest.approx(-3.0, rel=1e-12)


@pytest.mark.parametrize(("mm_per_unit", "size_mm"), [(1e-9, None), (1e9, None), (None, 1e7), (None, 1e-4)])
def test_a_scale_that_puts_the_mesh_outside_a_micrometre_to_a_kilometre_is_refused(mm_per_unit, size_mm):
    with pytest.raises(SSSInputError, match="choose a scale that makes it 0.001 to 1e\\+06 mm"):
        scale_to_mm(load_box(), size_mm=size_mm, mm_per_unit=mm_per_unit)


def test_values_derived_from_a_mesh_are_worked_out_once_and_read_only():
    from sss_core.lighting.light import bounding_sphere

    mesh = load_model("bunny")
    lower, upper = mesh.bounds
    assert mesh.bounds[0] is lower and bounding_sphere(mesh) is bounding_sphere(mesh)
    assert not lower.flags.writeable and not mesh.face_normals().flags.writeable
    np.testing.assert_array_equal(lower, mesh.vertices.min(axis=0))
    centre, radius = bounding_sphere(mesh)
    assert radius == pytest.approx(float(np.linalg.norm(mesh.vertices - (lower + upper) / 2, axis=1).max()) * 1.001)
