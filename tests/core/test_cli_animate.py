"""``sss animate`` and ``sss bench --deform`` as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest
import pyvista as pv

from sss_core.commands.cli import main
from sss_core.geometry.models import load_box, load_sphere

from ..refusals import assert_one_sentence_refusal

TINY = ["--resolution", "16", "--shadow-map", "64", "--width", "96", "--height", "72", "--no-progress"]


def test_animate_a_twist_to_a_gif_with_per_frame_json(tmp_path, capsys):
    code = main(["animate", "--model", "bunny", "--deform", "twist", "--frames", "4", *TINY,
                 "--out", str(tmp_path / "twist.gif"), "--json", str(tmp_path / "twist.json")])
    assert code == 0, capsys.readouterr().err
    report = json.loads((tmp_path / "twist.json").read_text())
    assert report["frames"] == 4
    for key in ("frame_ms", "components", "render_ms", "occupied_voxels", "grid_shapes"):
        assert len(report[key]) == 4, key
    assert report["components"] == [1, 1, 1, 1]
    assert report["resolution"] == 16 and report["model"] == "bunny" and report["deformer"] == "twist"
    assert report["antialias"] == "fxaa"  # the movies' default
    assert report["amplitude"] == 0.6 and report["speed"] == pytest.approx(24.0 / 4)
    assert all(ms > 0 for ms in report["frame_ms"])
    frames = iio.imread(tmp_path / "twist.gif", index=None)
    assert frames.shape[:3] == (4, 72, 96)
    assert not np.array_equal(frames[0], frames[1])  # it moves
    assert "wrote" in capsys.readouterr().out


def test_animate_the_blobs_counts_two_one_two_parts(tmp_path):
    code = main(["animate", "--model", "blobs", "--frames", "8", *TINY, "--json", str(tmp_path / "blobs.json")])
    assert code == 0
    components = json.loads((tmp_path / "blobs.json").read_text())["components"]
    assert components[0] == 2 and 1 in components and components[-1] == 2


def test_animate_a_sequence_folder_to_png_frames(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for number, radius in ((1, 1.0), (2, 1.3), (3, 1.6)):
        sphere = load_sphere(radius=radius, subdivisions=2)
        faces = np.hstack([np.full((len(sphere.faces), 1), 3), sphere.faces]).ravel()
        pv.PolyData(sphere.vertices, faces).save(frames / f"f{number}.stl")
    out = str(tmp_path / "png") + "/"
    code = main(["animate", "--sequence", str(frames), *TINY, "--out", out, "--json", str(tmp_path / "seq.json")])
    assert code == 0
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == [f"frame_0000{i}.png" for i in range(3)]
    report = json.loads((tmp_path / "seq.json").read_text())
    assert report["labels"] == ["f1.stl", "f2.stl", "f3.stl"] and report["kind"] == "sequence"
    assert report["occupied_voxels"][0] < report["occupied_voxels"][2]  # the spheres grow at a fixed voxel size


def _open_box_folder(tmp_path):
    folder = tmp_path / "seq"
    folder.mkdir()
    box = load_box()
    for name, faces in (("a1.ply", box.faces), ("a2.ply", box.faces[3:])):
        pv.PolyData(box.vertices, np.hstack([np.full((len(faces), 1), 3), faces]).ravel()).save(folder / name)
    return folder


@pytest.mark.parametrize(
    ("args", "names", "value", "message"),
    [
        (["--model", "bunny", "--deform", "melt"], "deformer", "melt", "Unknown deformer 'melt'; use one of twist, bend"),
        (["--model", "bunny"], ("--deform", "--model", "--sequence"), None, "Say what moves"),
        (["--model", "dragon", "--deform", "twist"], (), "dragon", "may not be animated"),
        (["--model", "blobs", "--deform", "bend"], ("--model blobs", "--deform"), None, "blobs move on their own"),
        (["--model", "sphere", "--deform", "twist", "--amplitude", "9"], "--amplitude", "9", "from -1.5 to 1.5"),
        (["--model", "sphere", "--deform", "wave", "--amplitude", "0.3"], ("--amplitude", "--deform wave"), "0.3",
         "from -0.25 to 0.25"),
        (["--model", "sphere", "--deform", "twist", "--frames", "0"], "--frames", "0", "number of frames"),
        (["--model", "sphere", "--deform", "twist", "--out", "{tmp}/movie.avi"], (), "movie.avi", "cannot encode"),
        (["--model", "sphere", "--deform", "twist", "--out", "{tmp}/nowhere/movie.mp4"], (), "nowhere",
         "does not exist"),
        (["--model", "sphere", "--deform", "twist", "--json", "{tmp}/nowhere/x.json"], "--json", "nowhere/x.json",
         "does not exist"),
        (["--sequence", "{tmp}/empty"], "folder", "empty", "holds no mesh frames"),
        (["--sequence", "{tmp}/seq", "--model", "bunny"], ("--sequence", "--model"), None, "without --model or --deform"),
        (["--sequence", "{tmp}/seq"], (), "a2.ply", "'.*a2.ply' is not a closed mesh"),
        (["--model", "sphere", "--deform", "wave", "--material", "jade"], "material", "jade", "Unknown material"),
        (["--model", "sphere", "--deform", "twist", "--antialias", "ssaa"], "--antialias", "ssaa", "fxaa"),
    ],
)
def test_bad_input_gives_one_sentence_and_exit_code_2(tmp_path, capsys, monkeypatch, args, names, value, message):
    import re

    monkeypatch.chdir(tmp_path)  # where the movie would go when no --out is named: nothing may be left there either
    (tmp_path / "empty").mkdir()
    _open_box_folder(tmp_path)
    # --frames 2 first: a case's own --frames comes later and wins.
    code = main(["animate", "--frames", "2", *TINY, *[a.replace("{tmp}", str(tmp_path)) for a in args]])
    assert code == 2
    err = capsys.readouterr().err
    assert re.search(message if ".*" in message else re.escape(message), err), err
    assert_one_sentence_refusal(err, names=names, value=value)
    assert not list((tmp_path).glob("*.mp4")) and not list(tmp_path.glob(".movie*"))


def test_a_bad_frame_in_a_real_process_leaves_no_movie_and_no_traceback(tmp_path):
    folder = _open_box_folder(tmp_path)
    out = subprocess.run([sys.executable, "-m", "sss_core.commands.cli", "animate", "--sequence", str(folder), *TINY,
                          "--out", str(tmp_path / "seq.mp4")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2
    assert_one_sentence_refusal(out.stderr.splitlines()[-1], names="a2.ply")
    assert "Traceback" not in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seq"]  # the partial movie is gone


def test_bench_deform_reports_per_frame_figures(tmp_path, capsys):
    code = main(["bench", "--model", "sphere", "--resolution", "16", "--shadow-map", "64", "--deform", "twist",
                 "--frames", "3", "--json", str(tmp_path / "bench.json")])
    assert code == 0
    printed = capsys.readouterr().out
    assert "sphere twist at resolution 16: 3 frames" in printed and "median" in printed
    row = json.loads((tmp_path / "bench.json").read_text())["animations"][0]
    assert len(row["frame_ms"]) == 3 and row["components"] == [1, 1, 1]
    assert row["min_frame_ms"] <= row["median_frame_ms"] <= row["max_frame_ms"]


def test_bench_model_means_models_and_the_mix_is_refused(tmp_path, capsys):
    code = main(["bench", "--model", "sphere", "--resolution", "16", "--shadow-map", "64", "--repeats", "1",
                 "--no-scipy", "--json", str(tmp_path / "bench.json")])
    assert code == 0
    rows = json.loads((tmp_path / "bench.json").read_text())["results"]
    assert [(r["model"], r["resolution"]) for r in rows] == [("sphere", 16)]
    capsys.readouterr()
    for args, names, value, message in (
            (["--model", "sphere", "--models", "box"], ["--model", "--models"], None,
             "Give --model or --models to sss bench, not both"),
            (["--resolution", "16", "--resolutions", "32"], ["--resolution", "--resolutions"], None,
             "Give --resolution or --resolutions"),
            (["--resolutions", "16,x"], "--resolutions", "x", "comma-separated whole numbers")):
        assert main(["bench", *args]) == 2
        err = capsys.readouterr().err
        assert message in assert_one_sentence_refusal(err, names=names, value=value)


def test_animate_with_no_output_named_writes_model_mp4_here_and_says_so(tmp_path, capsys, monkeypatch):
    """It once computed every frame and wrote nothing, silently."""
    monkeypatch.chdir(tmp_path)
    assert main(["animate", "--model", "sphere", "--deform", "squash", "--frames", "2", *TINY]) == 0
    captured = capsys.readouterr()
    assert "wrote sphere.mp4 (no output was named, so the movie went to the current folder)" in captured.out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sphere.mp4"]
    assert iio.imread(tmp_path / "sphere.mp4", index=None).shape[:3] == (2, 72, 96)
