"""Every file the core writes (VTI, VTP, JSON, PNG, movie frames) is atomic: a failed write keeps the old file.

The failures are injected where the real writers touch the disk (VTK's and
Pillow's save, a full disk); what is checked is the core's own path: the old
file intact, no temporary file left, one sentence.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv
from PIL import Image

from sss_core.errors import SSSInputError
from sss_core.outputs.io import write_fields, write_json, write_surface
from sss_core.outputs.movie import MovieWriter
from sss_core.outputs.render import render_png
from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

OLD = b"the earlier file, which must survive"


@pytest.fixture(scope="module")
def box() -> SceneResult:
    return Pipeline().update(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))


def half_then(error: OSError):
    """A save that writes part of a file, then fails as a full disk or a lost mount would."""

    def save(self, filename, *args, **kwargs):
        Path(filename).write_bytes(b"half a file")
        raise error

    return save


WRITERS = {
    "fields.vti": (lambda result, path: write_fields(result, path), pv.ImageData, "save"),
    "surface.vtp": (lambda result, path: write_surface(result, path), pv.PolyData, "save"),
    "image.png": (lambda result, path: render_png(result, path, width=32, height=32), Image.Image, "save"),
}


@pytest.mark.parametrize("error", [OSError(errno.ENOSPC, "No space left on device"),
                                   OSError(errno.EACCES, "Permission denied"), OSError(errno.EIO, "I/O error")])
@pytest.mark.parametrize("name", sorted(WRITERS))
def test_a_failing_write_keeps_the_old_file(box, tmp_path, monkeypatch, name, error):
    write, owner, method = WRITERS[name]
    target = tmp_path / name
    target.write_bytes(OLD)
    monkeypatch.setattr(owner, method, half_then(error))
    with pytest.raises(SSSInputError) as caught:
        write(box, target)
    assert "\n" not in str(caught.value) and name in str(caught.value)
    assert target.read_bytes() == OLD
    assert os.listdir(tmp_path) == [name]


@pytest.mark.parametrize("name", sorted(WRITERS))
def test_a_successful_write_replaces_the_old_file_whole(box, tmp_path, name):
    write, _, _ = WRITERS[name]
    target = tmp_path / name
    target.write_bytes(OLD)
    write(box, target)
    assert target.read_bytes() != OLD and os.listdir(tmp_path) == [name]
    if name.endswith(".png"):
        assert np.asarray(Image.open(target)).shape == (32, 32, 3)
    else:
        assert pv.read(target).n_points > 0


def test_a_json_write_that_fails_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "stats.json"
    target.write_bytes(OLD)
    with pytest.raises(TypeError):  # a value JSON cannot hold: refused before the file is touched
        write_json({"seeds": object()}, target)
    assert target.read_bytes() == OLD

    def full_disk(descriptor):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(SSSInputError, match="disk is full"):
        write_json({"seeds": 3}, target)
    assert target.read_bytes() == OLD
    assert os.listdir(tmp_path) == ["stats.json"]


def test_json_statistics_round_trip(box, tmp_path):
    path = write_json(box.statistics(), tmp_path / "stats.json")
    assert json.loads(path.read_text())["grid_shape"] == list(box.grid.shape)


def test_a_png_frame_that_fails_keeps_the_earlier_frame(tmp_path, monkeypatch):
    folder = tmp_path / "frames"
    frame = np.zeros((16, 16, 3), dtype=np.uint8)
    with MovieWriter(str(folder) + "/", fps=24) as movie:
        movie.append(frame)
    first = sorted(folder.iterdir())
    old = first[0].read_bytes()
    monkeypatch.setattr(Image.Image, "save", half_then(OSError(errno.ENOSPC, "No space left on device")))
    with pytest.raises(SSSInputError, match="disk is full"), MovieWriter(str(folder) + "/", fps=24) as movie:
        movie.append(frame + 255)
    assert sorted(folder.iterdir()) == first and first[0].read_bytes() == old
