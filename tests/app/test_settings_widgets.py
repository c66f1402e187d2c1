"""The window's scene and light widgets offer exactly what the settings declare (sss_core.options.declared)."""

from __future__ import annotations

from sss_core.lighting.light import Light
from sss_core.options import declared
from sss_core.settings import SceneSettings


def _items(combo) -> list[str]:  # type: ignore[no-untyped-def]
    return [combo.itemText(i) for i in range(combo.count())]


def test_the_scene_widgets_offer_the_declared_choices_and_ranges(window) -> None:  # type: ignore[no-untyped-def]
    panel = window.scene_panel
    for widget, name in ((panel.mode, "coefficient_mode"), (panel.neighbourhood, "neighbourhood"),
                         (panel.backend, "backend")):
        assert _items(widget) == [str(c) for c in declared(SceneSettings, name).choices], name
    assert (panel.resolution.minimum(), panel.resolution.maximum()) == declared(SceneSettings, "resolution").range
    low, high = declared(SceneSettings, "size_mm").range
    assert low <= panel.size.minimum() < panel.size.maximum() <= high
    # The temperature slider spans the declared range: 0 at its left end, the maximum at its right.
    low, high = declared(SceneSettings, "temperature").range
    panel.temperature.setValue(panel.temperature.maximum())
    assert window.state.settings.temperature == high
    panel.temperature.setValue(panel.temperature.minimum())
    assert window.state.settings.temperature == low == 0.0


def test_the_light_widgets_stay_inside_the_declared_ranges(window) -> None:  # type: ignore[no-untyped-def]
    from app.qt.panels import LightPanel

    (panel,) = window.findChildren(LightPanel)
    field = declared(Light, "intensity")
    assert field.above < panel.intensity.minimum() and panel.intensity.maximum() <= field.maximum
    panel.intensity.setValue(panel.intensity.maximum())  # the largest value the window offers is a valid light
    assert window.state.settings.light.intensity == panel.intensity.maximum()
