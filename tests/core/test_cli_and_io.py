"""The ``sss`` command as a user runs it: real processes, real files."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import pyvista as pv

from sss_core.commands.cli import build_parser, main, settings_from_args
from sss_core.lighting.light import DEFAULT_LIGHT_DIRECTION
from sss_core.outputs.io import fields_image
from sss_core.pipeline import Pipeline
from sss_core.settings import DEFAULT_RESOLUTION, SceneSettings

from ..refusals import assert_one_sentence_refusal


def run_sss(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sss_core.commands.cli", *args], capture_output=True, text=True, timeout=300)


def test_a_headless_render_prints_no_warning_of_vtks_about_x(tmp_path):
    """Without a display VTK used to try X first and print 'WARN| bad X server connection' in raw colour codes."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    done = subprocess.run([sys.executable, "-m", "sss_core.commands.cli", "render", "--model", "sphere", "--resolution", "12",
                           "--width", "32", "--height", "24", "--out", str(tmp_path / "image.png")],
                          capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "image.png").is_file()
    assert "bad X server" not in done.stderr and "\x1b[" not in done.stderr, done.stderr


def test_render_writes_every_export_with_the_interface_names(tmp_path):
    out = run_sss("render", "--model", "sphere", "--resolution", "16", "--shadow-map", "96", "--width", "160",
                  "--height", "120", "--out", str(tmp_path / "image.png"), "--fields", str(tmp_path / "fields.vti"),
                  "--surface", str(tmp_path / "surface.vtp"), "--json", str(tmp_path / "stats.json"))
    assert out.returncode == 0, out.stderr
    fields = pv.read(tmp_path / "fields.vti")
    for name, components in [("occupancy", 1), ("kappa", 3), ("seed_irradiance", 3), ("optical_depth", 3), ("radiance", 3)]:
        assert name in fields.point_data
        array = fields.point_data[name]
        assert (array.shape[1] if array.ndim == 2 else 1) == components
    assert fields.point_data["occupancy"].dtype == np.uint8
    for name in ("light_intensity", "neighbourhood", "coefficient_mode", "radiance_model", "voxel_size_mm"):
        assert name in fields.field_data
    assert str(fields.field_data["radiance_model"][0]) == "paper"
    assert fields.spacing[0] == pytest.approx(float(fields.field_data["voxel_size_mm"][0]))
    surface = pv.read(tmp_path / "surface.vtp")
    assert surface.point_data["radiance"].shape == (surface.n_points, 3)
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert {"grid_shape", "voxel_size_mm", "occupied_voxels", "seeds", "timings_ms"} <= set(stats)
    assert {"grid", "solve", "shade"} <= set(stats["timings_ms"])
    image = pv.read(tmp_path / "image.png")
    assert image.dimensions[:2] == (160, 120)


def test_vti_point_order_matches_the_grid():
    result = Pipeline().update(SceneSettings(model="box", resolution=10, shadow_map_resolution=64))
    image = fields_image(result)
    grid = result.grid
    occupied = np.argwhere(grid.occupancy)[0]
    point = grid.origin + occupied * grid.voxel_size
    index = image.find_closest_point(point)
    assert image.point_data["occupancy"][index] == 1
    np.testing.assert_allclose(image.point_data["optical_depth"][index], result.paths.optical_depth[tuple(occupied)])
    assert image.point_data["occupancy"][image.find_closest_point(grid.origin)] == 0


def test_negative_vectors_are_values_not_options(tmp_path):
    code = main(["render", "--model", "sphere", "--resolution", "12", "--shadow-map", "64", "--light-dir", "-1,-0.5,0.3",
                 "--json", str(tmp_path / "stats.json")])
    assert code == 0
    settings = json.loads((tmp_path / "stats.json").read_text())
    assert settings["seeds"] > 0


def test_a_file_that_is_not_a_mesh_fails_cleanly_in_a_real_process(tmp_path):
    bogus = tmp_path / "bogus.stl"
    bogus.write_bytes(b"\x00\x01garbage")
    out = run_sss("render", "--model", str(bogus), "--resolution", "12")
    assert out.returncode == 2
    assert out.stderr.startswith("sss: ")
    assert_one_sentence_refusal(out.stderr, names="bogus.stl")


def test_bench_prints_figures_beside_scipy(tmp_path, capsys):
    code = main(["bench", "--models", "sphere", "--resolutions", "16", "--repeats", "1", "--shadow-map", "96",
                 "--json", str(tmp_path / "bench.json")])
    assert code == 0
    table = capsys.readouterr().out
    assert "scipy_solve_ms" in table and "relight_ms" in table
    rows = json.loads((tmp_path / "bench.json").read_text())["results"]
    row = rows[0]
    for key in ("relight_ms", "full_ms", "solve_ms", "scipy_solve_ms", "max_rel_diff_vs_scipy"):
        assert key in row
    assert row["max_rel_diff_vs_scipy"] <= 1e-6


def test_bench_times_several_stencils_side_by_side_each_exact_against_scipy(tmp_path, capsys):
    code = main(["bench", "--models", "sphere", "--resolutions", "12", "--repeats", "1", "--shadow-map", "64",
                 "--neighbourhoods", "26,98", "--json", str(tmp_path / "bench.json")])
    assert code == 0
    rows = json.loads((tmp_path / "bench.json").read_text())["results"]
    assert [row["neighbourhood"] for row in rows] == [26, 98]
    assert rows[1]["edges"] > 2 * rows[0]["edges"]  # scipy got the wider graph
    assert all(row["max_rel_diff_vs_scipy"] <= 1e-9 for row in rows)


@pytest.mark.parametrize(("options", "names", "value", "message"), [
    (["--neighbourhoods", "26,97"], "--neighbourhoods", "97",
     "--neighbourhoods must be comma-separated stencils from 6, 18, 26, 98, 290"),
    (["--neighbourhoods", "26,"], "--neighbourhoods", "", "'' is not one"),
    (["--neighbourhoods", "98", "--neighbourhood", "26"], ["--neighbourhood", "--neighbourhoods"], None,
     "Give --neighbourhood or --neighbourhoods"),
    (["--neighbourhoods", "26,98", "--deform", "twist"], ["--deform", "--neighbourhoods"], None,
     "--deform times one stencil"),
])
def test_bench_refuses_a_bad_stencil_list_in_one_sentence(options, names, value, message, capsys):
    assert main(["bench", "--models", "sphere", "--resolutions", "12", "--repeats", "1", "--no-scipy", *options]) == 2
    err = capsys.readouterr().err
    assert message in assert_one_sentence_refusal(err, names=names, value=value)


def test_render_with_no_output_writes_the_model_image_here_and_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["render", "--model", "sphere", "--resolution", "12", "--shadow-map", "64", "--width", "48",
                 "--height", "32"])
    assert code == 0
    assert os.listdir(tmp_path) == ["sphere.png"]
    assert "wrote sphere.png (no output was named" in capsys.readouterr().out
    assert pv.read(tmp_path / "sphere.png").dimensions[:2] == (48, 32)


def test_render_defaults_are_the_windows_back_lit_scene():
    from sss_core.geometry.camera import framing
    from sss_core.scenes import defaults

    args = build_parser().parse_args(["render"])
    assert (args.model, args.material, args.resolution) == ("bunny", "marble", DEFAULT_RESOLUTION)
    assert args.light_dir == DEFAULT_LIGHT_DIRECTION and args.exposure == defaults.EXPOSURE_STOPS
    settings = settings_from_args(args)
    assert settings.light == defaults.default_scene().light
    camera = framing(np.full(3, -1.0), np.full(3, 1.0), azimuth=args.azimuth, elevation=args.elevation,
                     view_angle=args.view_angle, zoom=args.zoom)
    forward = np.subtract(camera.focal_point, camera.position)
    # Back-lit: the light is on the far side of the object, seen from the camera, and above it.
    assert np.dot(forward / np.linalg.norm(forward), settings.light.unit_direction) > 0.5
    assert settings.light.unit_direction[2] > 0


def test_the_default_view_is_the_windows_camera():
    """The window frames the object from centre + radius / sin(15°) · 0.95 along (-0.25, -1, 0.22) (app/render)."""
    from sss_core.geometry.models import load_bunny
    from sss_core.scenes.defaults import default_view

    mesh = load_bunny()
    lower, upper = mesh.bounds
    centre, radius = (lower + upper) / 2, np.linalg.norm(upper - lower) / 2
    direction = np.array([-0.25, -1.0, 0.22]) / np.linalg.norm([-0.25, -1.0, 0.22])
    camera = default_view(mesh)
    np.testing.assert_allclose(camera.position, centre + radius / np.sin(np.radians(15.0)) * 0.95 * direction)
    np.testing.assert_allclose(camera.focal_point, centre)
    assert camera.view_angle == 30.0


def test_a_reader_that_closes_the_pipe_early_ends_the_command_silently():
    # `sss teach ... | head -c 20`: the reader goes away after a few bytes of a 1.7 MB answer.
    process = subprocess.Popen([sys.executable, "-m", "sss_core.commands.cli", "teach", "--graph", "slice", "--model", "sphere",
                                "--resolution", "48", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout is not None and process.stderr is not None
    assert process.stdout.read(20).startswith(b"{")
    process.stdout.close()
    error = process.stderr.read().decode()
    assert process.wait(timeout=120) == 141
    assert error == ""
