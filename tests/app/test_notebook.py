"""The notebook API and examples/explore.ipynb: the notebook runs in a real kernel, with the static fallback."""

from __future__ import annotations

import ast
import base64
import io
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import pyvista as pv

import app.notebook as sss
from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light
from sss_core.outputs.io import write_fields
from sss_core.pipeline import STAGES
from sss_core.solver.paths import trace_path

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "explore.ipynb"


@pytest.fixture(scope="module")
def sphere():  # type: ignore[no-untyped-def]
    return sss.compute("sphere", resolution=12, shadow_map_resolution=48)


def test_the_example_notebook_run_by_nbconvert_saves_pictures_and_a_finished_progress_bar(tmp_path):
    """``jupyter nbconvert --execute``, a real process: no browser draws widgets, so every view is saved as a PNG.

    nbconvert sets ``JPY_SESSION_NAME``, as a Jupyter server does, which once made the notebook take it for
    JupyterLab: its views were saved as trame widgets that show nothing, and its progress bar as a widget
    reading 0/9.
    """
    import nbformat
    from PIL import Image

    # The kernel is ipykernel's python3, which jupyter_client starts with this interpreter; it imports this
    # checkout's packages, not whichever checkout is installed in editable mode.
    env = {k: v for k, v in os.environ.items() if k not in (sss.BACKEND_VARIABLE, "JPY_SESSION_NAME")}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    folder = tmp_path / "notebook"  # the kernel's working folder: the notebook's own
    folder.mkdir()
    shutil.copy(NOTEBOOK, folder / NOTEBOOK.name)
    done = subprocess.run([sys.executable, "-m", "nbconvert", "--to", "notebook", "--execute",
                           "--ExecutePreprocessor.timeout=240", "--output-dir", str(tmp_path / "out"),
                           str(folder / NOTEBOOK.name)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    notebook = nbformat.read(tmp_path / "out" / NOTEBOOK.name, as_version=4)
    cells = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert "resolution=24" in cells[0].source  # the executed notebook stays tiny
    outputs = [output for cell in cells for output in cell.get("outputs", [])]
    assert not [output for output in outputs if output.output_type == "error"]
    assert not [output for output in outputs if "application/vnd.jupyter.widget-view+json" in output.get("data", {})]
    # The progress bar is text, saved as it ended: every stage done.
    bar = "".join(output.text for output in cells[0].outputs if output.get("name") == "stderr")
    assert f"{len(STAGES)}/{len(STAGES)}" in bar.replace("\n", "\r").strip().split("\r")[-1]
    images = [Image.open(io.BytesIO(base64.b64decode(output.data["image/png"])))
              for output in outputs if "image/png" in output.get("data", {})]
    assert len(images) == 3 and all(image.size == sss.WINDOW_SIZE for image in images)
    # The three views differ: the surface, the slices through it, the path drawn over it.
    pixels = [np.asarray(image.convert("RGB"), dtype=np.int16) for image in images]
    assert all(np.abs(a - b).mean() > 0.5 for i, a in enumerate(pixels) for b in pixels[i + 1:])
    shape = ast.literal_eval(cells[0].outputs[-1].data["text/plain"])  # ((nx, ny, nz), seeds, backend)
    assert shape[2] == "static" and max(shape[0]) == 26
    printed = "".join(output.get("text", "") for output in cells[-1].outputs)
    assert "optical_depth" in printed and "path_length_mm" in printed
    assert sorted(p.name for p in folder.iterdir()) == [NOTEBOOK.name]  # the notebook writes no file


def test_the_kernel_is_this_interpreter():
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    spec = KernelSpecManager().get_kernel_spec("python3")
    manager = KernelManager(kernel_name="python3")
    command = manager.format_kernel_cmd() if hasattr(manager, "format_kernel_cmd") else spec.argv
    assert Path(command[0]).resolve() == Path(sys.executable).resolve()


def test_the_drawn_path_is_the_tools_and_the_files(sphere, tmp_path):
    """The path scene_view draws is trace_path's, and following the .vti's predecessor array gives the same points."""
    point = (3.0, -2.0, 1.0)
    plotter = sss.scene_view(sphere, path=point, channel=1, window_size=(64, 48))
    drawn = np.asarray(plotter.actors["path"].mapper.dataset.points)
    plotter.close()
    numbers = sss.path_numbers(sphere, point, channel=1)
    voxel = int(np.ravel_multi_index(numbers["voxel"], sphere.grid.shape))
    np.testing.assert_allclose(drawn, sphere.grid.centres(trace_path(sphere.paths, voxel, channel=1)))
    assert numbers["path_voxels"] == len(drawn) and numbers["seed_mm"] == pytest.approx(tuple(drawn[-1]))
    image = pv.read(write_fields(sphere, tmp_path / "fields.vti"))
    at = image.find_closest_point(drawn[0])
    traced = [at]
    while image.point_data["predecessor"][traced[-1], 1] >= 0:
        traced.append(int(image.point_data["predecessor"][traced[-1], 1]))
    np.testing.assert_allclose(image.points[traced], drawn, atol=1e-9)
    assert numbers["radiance"][1] == pytest.approx(sphere.settings.light.rgb_intensity[1]
                                                   * np.exp(-numbers["optical_depth"][1]))


def test_the_backend_is_trame_only_under_a_jupyter_server_with_pyvistas_trame_backend(sphere, monkeypatch):
    import pyvista.jupyter
    import pyvista.jupyter.notebook

    monkeypatch.delenv(sss.BACKEND_VARIABLE, raising=False)
    monkeypatch.delenv("JPY_SESSION_NAME", raising=False)
    # A registry of PyVista's notebook backends of this test's own, holding a trame backend that keeps what it is given
    # (pyvista.jupyter.notebook holds the registry too, and the real trame-pyvista plugin is not to be loaded into it).
    registry: dict = {}
    monkeypatch.setattr(pyvista.jupyter, "_custom_backends", registry)
    monkeypatch.setattr(pyvista.jupyter.notebook, "_custom_backends", registry)
    monkeypatch.setattr(pyvista.jupyter, "_custom_backend_sources", {})
    monkeypatch.setattr(pyvista.jupyter, "_entry_points_loaded", True)
    shown = []
    pv.register_jupyter_backend("trame", lambda plotter, **_: shown.append(plotter) or "a widget", override=True)
    assert sss.notebook_backend() == "static"  # nbclient, a plain kernel
    monkeypatch.setenv("JPY_SESSION_NAME", "/home/someone/explore.ipynb")
    assert sss.notebook_backend() == "static"  # nbconvert names the session too, but this process's parent is no server
    # A real process called jupyter-lab, as `jupyter lab` runs, standing as the kernel's parent.
    server = subprocess.Popen(["bash", "-c", "exec -a jupyter-lab sleep 120"])
    try:
        monkeypatch.setattr(os, "getppid", lambda: server.pid)
        for _ in range(200):  # until bash has replaced itself with the renamed sleep
            if sss.launched_by_a_jupyter_server(psutil.Process(server.pid).cmdline()):
                break
            time.sleep(0.05)
        assert sss.notebook_backend() == "trame"
    finally:
        server.kill()
        server.wait()
    monkeypatch.setattr(os, "getppid", lambda: server.pid)  # gone: the session name alone decides, as before
    assert sss.notebook_backend() == "trame"
    sss.show(sphere, slices="radiance", path=(0.0, 0.0, 0.0))
    assert len(shown) == 1 and {"path", "path-seed", "path-start"} <= set(shown[0].actors)
    shown[0].close()  # a notebook keeps its plotters open; this one is done
    monkeypatch.setenv(sss.BACKEND_VARIABLE, "static")
    assert sss.notebook_backend() == "static"
    monkeypatch.delenv(sss.BACKEND_VARIABLE)
    monkeypatch.setattr(pyvista.jupyter, "_custom_backends", {})
    monkeypatch.setattr(pyvista.jupyter, "_entry_points_loaded", True)  # and no trame-pyvista plugin installed
    assert sss.notebook_backend() == "static"


@pytest.mark.parametrize(("call", "message"), [
    (lambda r: sss.scene_view(r, slices="temperature"), "slice_field must be one of"),
    (lambda r: sss.scene_view(r, channel=3), "slice_channel must be 0, 1 or 2"),
    (lambda r: sss.scene_view(r, slice_position=(0.5, 2.0, 0.5)), "slice_position must be from 0 to 1"),
    (lambda r: sss.scene_view(r, exposure=float("nan")), "exposure must be a number"),
    (lambda r: sss.scene_view(r, path=(1.0, 2.0)), "three finite numbers"),
    (lambda r: sss.scene_view(r, path=(1.0, float("inf"), 0.0)), "three finite numbers"),
    (lambda r: sss.scene_view(r, path="centre"), "three finite numbers"),
    (lambda r: sss.scene_view(r, window_size=(8, 8)), "window size must be"),
    (lambda r: sss.show(r, backend="vr"), "backend must be trame or static"),
    (lambda r: sss.path_numbers(r, (0.0, 0.0, 0.0), channel=-1), "channel must be 0, 1 or 2"),
    (lambda r: sss.compute("sphere", resolution=12, colour="red"), r"Unknown scene settings \['colour'\]"),
    (lambda r: sss.compute("sphere", resolution=12, light=(1, 0, 0)), "light must be a Light or a table"),
    (lambda r: sss.compute("sphere", resolution=12, material="jelly"), "jelly"),
    (lambda r: sss.compute("no_such_model.ply", resolution=12), "no_such_model.ply"),
    (lambda r: sss.compute("sphere", resolution=0), "resolution must be a whole number from 8"),
])
def test_bad_input_is_one_sentence(sphere, call, message):
    with pytest.raises(SSSInputError, match=message):
        call(sphere)


def test_a_bad_backend_variable_is_one_sentence(monkeypatch):
    monkeypatch.setenv(sss.BACKEND_VARIABLE, "vr")
    with pytest.raises(SSSInputError, match="SSS_NOTEBOOK_BACKEND is 'vr'"):
        sss.notebook_backend()


def test_a_point_no_light_reaches_is_one_sentence():
    """Two blobs lit along their axis: the far one is in the near one's shadow."""
    result = sss.compute("blobs", resolution=16, shadow_map_resolution=64, light=Light(direction=(1.0, 0.0, 0.0)))
    unreached = result.grid.occupancy & ~np.isfinite(result.paths.depth_by_channel[0])
    point = result.grid.centres(np.flatnonzero(unreached)[:1])[0]
    with pytest.raises(SSSInputError, match="No light reaches the voxel nearest to"):
        sss.path_numbers(result, point)
