"""The scene panel's material combos edit the scene's MaterialSpec: options the combos do not show are kept."""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.state.session import session_data
from sss_core.medium.material import MaterialSpec

from .conftest import open_window, settle


@pytest.fixture
def veined_window(qtbot, small_settings):  # type: ignore[no-untyped-def]
    yield from open_window(qtbot, replace(small_settings, material="veined:marble+ketchup,scale=4,seed=3,eta=1.4"))


def test_choosing_another_preset_keeps_the_mix_s_scale_seed_and_given_eta(veined_window):
    panel = veined_window.scene_panel
    assert panel.preset.currentText() == "marble" and panel.mix.currentText() == "veined"
    index = panel.secondary.findText("skin1")
    panel.secondary.setCurrentIndex(index)
    panel.secondary.activated.emit(index)
    settle(veined_window)
    spec = veined_window.state.result.settings.material
    assert spec == MaterialSpec("veined", "marble", "skin1", scale_mm=4.0, seed=3, eta=1.4)
    assert session_data(veined_window.state, None)["settings"]["material"] == "veined:marble+skin1,scale=4,seed=3,eta=1.4"
