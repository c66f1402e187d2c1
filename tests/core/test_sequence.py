"""Mesh sequences from files: folders in natural order, ParaView .pvd series, bad frames named."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh, is_closed_and_oriented
from sss_core.geometry.models import load_box, load_sphere
from sss_core.geometry.sequence import load_frame, sequence_frames
from sss_core.scenes.animation import Animation, AnimationSpec


def _polydata(mesh: Mesh) -> pv.PolyData:
    faces = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    return pv.PolyData(mesh.vertices, faces)


def _sphere(radius: float, shift: float = 0.0) -> Mesh:
    sphere = load_sphere(radius=radius, subdivisions=2)
    return Mesh(sphere.vertices + [shift, 0.0, 0.0], sphere.faces, "sphere")


@pytest.fixture
def folder(tmp_path):
    # Names sort differently as text (frame_10 < frame_2) and by number; frame_10 is the largest sphere.
    for number, radius in ((1, 1.0), (2, 1.5), (10, 2.0)):
        _polydata(_sphere(radius, shift=number)).save(tmp_path / f"frame_{number}.ply")
    (tmp_path / "readme.txt").write_text("not a frame")
    return tmp_path


def test_a_folder_plays_in_natural_order_at_the_first_frames_scale(folder):
    animation = Animation(AnimationSpec(kind="sequence", path=str(folder)), size_mm=40.0)
    assert animation.n_frames == 3
    assert [animation.frame(i).label for i in range(3)] == ["frame_1.ply", "frame_2.ply", "frame_10.ply"]
    sizes = [animation.frame(i).mesh_mm.longest_side for i in range(3)]
    np.testing.assert_allclose(sizes, [40.0, 60.0, 80.0], rtol=0.02)  # the first frame's scale for all: growth kept
    centres = [np.mean(animation.frame(i).mesh_mm.bounds, axis=0)[0] for i in range(3)]
    np.testing.assert_allclose(np.diff(centres), [20.0, 160.0], rtol=0.02)  # and the motion (x shift of 1 and 8)
    assert animation.frame(time_s=3.0 / animation.fps).label == "frame_1.ply"  # a time past the end loops
    assert all(is_closed_and_oriented(animation.frame(i).mesh_mm) for i in range(3))


def test_stl_frames_with_unshared_vertices_are_welded(tmp_path):
    _polydata(load_box()).save(tmp_path / "box.stl")
    mesh = load_frame(sequence_frames(tmp_path)[0])
    assert is_closed_and_oriented(mesh) and mesh.volume() > 0


def test_a_frame_that_is_not_closed_is_refused_by_name(folder):
    box = load_box()
    _polydata(Mesh(box.vertices, box.faces[2:], "open")).save(folder / "frame_3.ply")
    animation = Animation(AnimationSpec(kind="sequence", path=str(folder)))
    assert animation.frame(1).label == "frame_2.ply"
    with pytest.raises(SSSInputError, match=r"The frame '.*frame_3\.ply' is not a closed mesh"):
        animation.frame(2)


def test_a_folder_without_meshes_and_a_missing_path_are_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("")
    with pytest.raises(SSSInputError, match="holds no mesh frames"):
        Animation(AnimationSpec(kind="sequence", path=str(tmp_path)))
    with pytest.raises(SSSInputError, match="does not exist"):
        Animation(AnimationSpec(kind="sequence", path=str(tmp_path / "nowhere")))


def _pvd(path, entries):
    rows = "\n".join(f'    <DataSet timestep="{t}" part="{part}" file="{name}"/>' for t, part, name in entries)
    path.write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{rows}\n'
                    "  </Collection>\n</VTKFile>\n")
    return path


def test_a_pvd_series_plays_in_timestep_order_and_joins_parts(tmp_path):
    (tmp_path / "data").mkdir()
    for step, radius in ((0, 1.0), (1, 1.2), (2, 1.4)):
        _polydata(_sphere(radius)).save(tmp_path / "data" / f"s{step}.vtp")
    # A volume part: a box of hexahedra next to the sphere; its surface is extracted and triangulated.
    cells = pv.ImageData(dimensions=(4, 4, 4), spacing=(0.3, 0.3, 0.3), origin=(3.0, 0.0, 0.0)).cast_to_unstructured_grid()
    cells.save(tmp_path / "data" / "cube.vtu")
    series = _pvd(tmp_path / "series.pvd", [(2, 0, "data/s2.vtp"), (0, 0, "data/s0.vtp"), (0, 1, "data/cube.vtu"),
                                            (1, 0, "data/s1.vtp")])
    frames = sequence_frames(series)
    assert [f.timestep for f in frames] == [0.0, 1.0, 2.0]
    assert [f.label for f in frames] == ["s0.vtp", "s1.vtp", "s2.vtp"]
    first = load_frame(frames[0])
    assert is_closed_and_oriented(first)
    assert first.bounds[1][0] == pytest.approx(3.9)  # the cube's far side: both parts are in the frame
    animation = Animation(AnimationSpec(kind="sequence", path=str(series)))
    assert animation.n_frames == 3
    assert animation.frame(2).mesh_mm.volume() > animation.frame(1).mesh_mm.volume()


def test_a_pvd_entry_whose_file_is_missing_is_named(tmp_path):
    _polydata(_sphere(1.0)).save(tmp_path / "a.vtp")
    series = _pvd(tmp_path / "run.pvd", [(0, 0, "a.vtp"), (1, 0, "b.vtp")])
    with pytest.raises(SSSInputError, match=r"The file '.*b\.vtp' that 'run\.pvd' lists does not exist"):
        sequence_frames(series)
    (tmp_path / "broken.pvd").write_text("<VTKFile><Collection>")
    with pytest.raises(SSSInputError, match="not valid XML"):
        sequence_frames(tmp_path / "broken.pvd")
    (tmp_path / "empty.pvd").write_text('<VTKFile type="Collection"><Collection/></VTKFile>')
    with pytest.raises(SSSInputError, match="no Collection of DataSet entries"):
        sequence_frames(tmp_path / "empty.pvd")
