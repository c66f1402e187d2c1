"""Movies: .mp4 and .gif read back with the right frames and size, PNG folders, atomic writes, bad outputs."""

from __future__ import annotations

import os

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.outputs.movie import MovieWriter, write_movie


def _frames(count: int, height: int = 42, width: int = 64) -> list[np.ndarray]:
    # Distinct frames (a moving bar), since GIF writers merge identical neighbours.
    frames = []
    for k in range(count):
        image = np.full((height, width, 3), 40, dtype=np.uint8)
        image[:, (k * 7) % width: (k * 7) % width + 6] = (250, 200, 60)
        frames.append(image)
    return frames


def test_an_mp4_reads_back_as_h264_with_every_frame_at_an_even_size(tmp_path):
    path = write_movie(_frames(9, height=43, width=65), tmp_path / "bar.mp4", fps=12)
    reader = imageio.get_reader(path)
    try:
        assert reader.count_frames() == 9
        assert reader.get_data(0).shape == (42, 64, 3)  # yuv420p needs even sides: the odd row and column go
        meta = reader.get_meta_data()
        assert meta["fps"] == pytest.approx(12.0)
        assert meta["codec"].startswith("h264")
        assert abs(int(reader.get_data(3)[20, 23, 0]) - 250) < 30  # the bar is where it was drawn
    finally:
        reader.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bar.mp4"]  # no temporary file left


def test_a_gif_reads_back_with_every_frame(tmp_path):
    path = write_movie(_frames(6), tmp_path / "bar.gif", fps=10)
    frames = iio.imread(path, index=None)
    assert frames.shape[:3] == (6, 42, 64)
    assert iio.immeta(path)["loop"] == 0


def test_a_folder_gets_numbered_png_frames_and_loses_stale_ones(tmp_path):
    target = str(tmp_path / "frames") + "/"
    write_movie(_frames(5), target)
    write_movie(_frames(3), target)  # a shorter second run
    names = sorted(os.listdir(tmp_path / "frames"))
    assert names == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    np.testing.assert_array_equal(iio.imread(tmp_path / "frames" / "frame_00002.png"), _frames(3)[2])


def test_a_failed_run_leaves_the_previous_movie_and_no_temporary_file(tmp_path):
    path = write_movie(_frames(4), tmp_path / "keep.gif")
    before = path.read_bytes()
    with pytest.raises(RuntimeError, match="stop"):
        with MovieWriter(path) as movie:
            movie.append(_frames(1)[0])
            raise RuntimeError("stop")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.gif"]


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("movie.avi", "extension this tool cannot encode"),
        ("movie", "extension this tool cannot encode"),
        ("missing/movie.mp4", "does not exist"),
        ("missing/frames/", "does not exist"),
    ],
)
def test_outputs_the_encoder_cannot_write_are_refused(tmp_path, name, message):
    with pytest.raises(SSSInputError, match=message):
        MovieWriter(str(tmp_path / name) + ("/" if name.endswith("/") else ""))


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a non-root POSIX user")
def test_a_folder_that_is_not_writable_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(SSSInputError, match="not writable"):
            MovieWriter(locked / "movie.mp4")
    finally:
        locked.chmod(0o700)


def test_frames_of_another_size_and_no_frames_are_refused(tmp_path):
    with pytest.raises(ValueError, match="every movie frame must be 64x42"):
        with MovieWriter(tmp_path / "mixed.gif") as movie:
            movie.append(_frames(1)[0])
            movie.append(_frames(1, height=30)[0])
    with pytest.raises(SSSInputError, match="No frames"):
        write_movie([], tmp_path / "empty.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.name != "posix", reason="POSIX file modes")
@pytest.mark.parametrize("name", ["perm.mp4", "perm.gif", "perm/"])
def test_movies_get_the_usual_file_permissions(tmp_path, name):
    previous = os.umask(0o022)
    try:
        written = write_movie(_frames(2), str(tmp_path / name) + ("/" if name.endswith("/") else ""))
    finally:
        os.umask(previous)
    files = sorted(written.iterdir()) if written.is_dir() else [written]
    assert files and all(f.stat().st_mode & 0o777 == 0o644 for f in files)  # not a temporary file's 0o600
