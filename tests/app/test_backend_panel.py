"""The scene panel's backend combo: the gpu backend on numba-cuda's simulator, and a refusal that keeps the scene."""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.state.session import session_data, validate_settings
from sss_core.backends.gpu import device
from sss_core.backends.gpu.device import cuda_device_count, simulated
from sss_core.errors import SSSInputError

from .conftest import open_window, settle

pytest.importorskip("numba_cuda", reason="the gpu extra (numba-cuda) is not installed")


def _choose(panel, text):  # type: ignore[no-untyped-def]
    index = panel.backend.findText(text)
    assert index >= 0
    panel.backend.setCurrentIndex(index)
    panel.backend.activated.emit(index)


@pytest.fixture
def box_window(qtbot, small_settings):  # type: ignore[no-untyped-def]
    """The window on a box at R = 8 with the 6-stencil: a thousand voxels, what the simulator runs in seconds."""
    yield from open_window(qtbot, replace(small_settings, model="box", resolution=8, shadow_map_resolution=24,
                                          neighbourhood=6))


@pytest.mark.slow  # the simulator: about a millisecond per CUDA thread
def test_choosing_gpu_runs_the_numba_cuda_stages_and_the_session_keeps_it(box_window):
    if not (simulated() or cuda_device_count() > 0):
        pytest.skip("neither a CUDA device nor numba-cuda's simulator")
    _choose(box_window.scene_panel, "gpu")
    settle(box_window, 300.0)
    result = box_window.state.result
    assert result.backend == "gpu" and result.paths.algorithm == "cuda-bricks"
    assert session_data(box_window.state, None)["settings"]["backend"] == "gpu"


def test_choosing_gpu_without_numba_cuda_says_why_and_keeps_the_cpu_scene(window, qtbot, monkeypatch):
    # As on a machine without the gpu extra: numba.cuda does not import.
    monkeypatch.setattr(device, "cuda_module", lambda: None)
    shown = window.state.result
    with qtbot.waitSignal(window.state.error, timeout=60_000) as said:
        _choose(window.scene_panel, "gpu")
    assert "needs numba-cuda, which is not installed" in said.args[0]
    settle(window)
    assert window.state.result is shown and window.state.settings.backend == "cpu"
    assert window.scene_panel.backend.currentText() == "cpu"


def test_a_session_with_an_unknown_backend_is_refused():
    with pytest.raises(SSSInputError, match="The setting backend must be one of cpu, gpu, auto; got 'cuda'"):
        validate_settings({"model": "sphere", "backend": "cuda"})
