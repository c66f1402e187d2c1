"""The scene panel's backend combo: the gpu backend on Warp's CPU device, and a refusal that keeps the scene."""

from __future__ import annotations

import pytest

from app.state.session import session_data, validate_settings
from sss_core.backends.gpu.device import DEVICE_VARIABLE, cuda_device_count
from sss_core.errors import SSSInputError

from .conftest import settle

pytest.importorskip("warp", reason="the gpu extra (warp-lang) is not installed")


def _choose(panel, text):  # type: ignore[no-untyped-def]
    index = panel.backend.findText(text)
    assert index >= 0
    panel.backend.setCurrentIndex(index)
    panel.backend.activated.emit(index)


def test_choosing_gpu_runs_the_warp_stages_and_the_session_keeps_it(window, monkeypatch):
    monkeypatch.setenv(DEVICE_VARIABLE, "cpu")
    _choose(window.scene_panel, "gpu")
    settle(window)
    result = window.state.result
    assert result.backend == "gpu" and result.paths.algorithm == "warp-bricks"
    assert session_data(window.state, None)["settings"]["backend"] == "gpu"


def test_choosing_gpu_without_one_says_why_and_keeps_the_cpu_scene(window, qtbot, monkeypatch):
    if cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device")
    monkeypatch.delenv(DEVICE_VARIABLE, raising=False)
    shown = window.state.result
    with qtbot.waitSignal(window.state.error, timeout=60_000) as said:
        _choose(window.scene_panel, "gpu")
    assert "needs an NVIDIA GPU" in said.args[0]
    settle(window)
    assert window.state.result is shown and window.state.settings.backend == "cpu"
    assert window.scene_panel.backend.currentText() == "cpu"


def test_a_session_with_an_unknown_backend_is_refused():
    with pytest.raises(SSSInputError, match="The setting backend must be one of cpu, gpu, auto; got 'cuda'"):
        validate_settings({"model": "sphere", "backend": "cuda"})
