"""Control panels. Each one shows part of the state and sets it; none knows another.

Every panel follows the same pattern: build the controls, ``_show(...)``
copies the state into them with their signals blocked, and each control's
signal sets one thing in the state.
"""

from __future__ import annotations

import math
from typing import Any

from qtpy import QtCore, QtGui, QtWidgets

from app.pictures import EXPOSURE_RANGE
from app.qt.quiet import quiet
from app.qt.range_editor import RangeEditor
from app.qt.throttle import DRAG_REDRAW_MS, Coalescer
from app.state import (
    CHANNEL_NAMES,
    COLOUR_MAPS,
    FRONT_PLAY_S,
    SLICE_FIELDS,
    SURFACE_COLOURINGS,
    AppState,
    angles_from_direction,
    direction_from_angles,
)
from app.state.path_density import STEPS_PER_DECADE, temperature_at, temperature_position, temperature_steps
from sss_core.geometry.models import BUILTIN_MODELS
from sss_core.lighting.light import Light
from sss_core.medium.material import HETEROGENEOUS_KINDS, PRESETS
from sss_core.options import declared
from sss_core.settings import SceneSettings
from sss_core.solver.graph import metrication_bounds_sentence


def _spin(low: float, high: float, step: float, decimals: int, suffix: str = "") -> QtWidgets.QDoubleSpinBox:
    spin = QtWidgets.QDoubleSpinBox()
    spin.setRange(low, high)
    spin.setSingleStep(step)
    spin.setDecimals(decimals)
    spin.setKeyboardTracking(False)  # one request per finished edit, not per keystroke
    if suffix:
        spin.setSuffix(suffix)
    return spin


class ScenePanel(QtWidgets.QWidget):
    """Model, material and grid: the inputs that need re-voxelizing or re-solving."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        form = QtWidgets.QFormLayout(self)
        self.model = QtWidgets.QComboBox()
        self.model.addItems(list(BUILTIN_MODELS))
        self.model.setToolTip("A built-in model; File > Open reads any PLY, OBJ, STL or OFF mesh.")
        self.preset = QtWidgets.QComboBox()
        self.preset.addItems(sorted(PRESETS))
        self.mix = QtWidgets.QComboBox()
        self.mix.addItems(["homogeneous", *HETEROGENEOUS_KINDS])
        self.mix.setToolTip("layered: a skin of the preset over the second material; veined: veins of the second one.")
        self.secondary = QtWidgets.QComboBox()
        self.secondary.addItems(sorted(PRESETS))
        self.mode = QtWidgets.QComboBox()
        self.mode.addItems([str(c) for c in declared(SceneSettings, "coefficient_mode").choices or ()])
        self.mode.setToolTip(
            "transport: kappa = sqrt(3 sa (sa + ss')), diffusion decay (default). "
            "extinction: kappa = sa + ss', the paper's wording; marble turns black within 1 cm."
        )
        self.size = _spin(1.0, 5000.0, 5.0, 1, " mm")
        self.resolution = QtWidgets.QSpinBox()
        low, high = declared(SceneSettings, "resolution").range
        self.resolution.setRange(int(low or 0), int(high or 0))
        self.resolution.setSingleStep(8)
        self.resolution.setKeyboardTracking(False)
        self.resolution.setToolTip("Voxels along the longest side.")
        self.neighbourhood = QtWidgets.QComboBox()
        self.neighbourhood.addItems([str(n) for n in declared(SceneSettings, "neighbourhood").choices or ()])
        self.neighbourhood.setToolTip(
            f"The solver's stencil: {metrication_bounds_sentence((26, 98, 290))}; 98 and 290 have about 4 and 10 "
            "times the edges and take 2-4 and 9-13 times the solve."
        )
        self.spreading = QtWidgets.QCheckBox("Diffusion level and spreading")
        self.spreading.setToolTip(
            "Off: the paper's model, L = I exp(-D) along the single best path. On: the same paths with "
            "diffusion's lit-face level, its decay through a slab and the light of the whole lit patch added up. "
            "It is a model of its own, beside the soft one of the slider below: choosing one sets the other aside."
        )
        # "One path <-> all paths": the soft model's temperature on a log scale, T = 0 (the paper's model) at the left.
        self._max_temperature = float(declared(SceneSettings, "temperature").maximum or 0.0)
        self.temperature = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.temperature.setRange(0, temperature_steps(self._max_temperature))
        self.temperature.setPageStep(STEPS_PER_DECADE // 2)
        self.temperature.setToolTip(
            "Left end: the paper's model, the light of the one best path to each voxel. To the right: the soft model, "
            "every path of the same voxel graph weighted by exp(-optical length / T) (T on a log scale, 0.01 to "
            f"{self._max_temperature:g}; 1 is the absorbing random walk, diffusion-like). Right-click the object to "
            "see the picked voxel's path density."
        )
        self.temperature_label = QtWidgets.QLabel()
        self.temperature_label.setWordWrap(True)
        temperature_box = QtWidgets.QWidget()
        column = QtWidgets.QVBoxLayout(temperature_box)
        column.setContentsMargins(0, 0, 0, 0)
        ends = QtWidgets.QHBoxLayout()
        ends.addWidget(QtWidgets.QLabel("one path"))
        ends.addStretch(1)
        ends.addWidget(QtWidgets.QLabel("all paths"))
        column.addWidget(self.temperature)
        column.addLayout(ends)
        column.addWidget(self.temperature_label)
        form.addRow("Model", self.model)
        form.addRow("Material", self.preset)
        form.addRow("Structure", self.mix)
        form.addRow("Second material", self.secondary)
        form.addRow("Coefficient", self.mode)
        form.addRow("Size", self.size)
        form.addRow("Resolution", self.resolution)
        form.addRow("Neighbourhood", self.neighbourhood)
        form.addRow("Radiance", self.spreading)
        form.addRow("One path ↔ all paths", temperature_box)
        self.backend = QtWidgets.QComboBox()
        self.backend.addItems([str(b) for b in declared(SceneSettings, "backend").choices or ()])
        self.backend.setToolTip(
            "What computes the scene: cpu (numba), gpu (numba-cuda kernels on an NVIDIA GPU, the gpu extra) or auto "
            "(the GPU where one is usable). A choice this machine cannot run is refused and the scene stays."
        )
        form.addRow("Backend", self.backend)
        self.backend.activated.connect(lambda i: state.update_settings(backend=self.backend.itemText(i)))
        self.model.activated.connect(lambda i: state.update_settings(model=self.model.itemText(i)))
        for combo in (self.preset, self.mix, self.secondary):
            combo.activated.connect(lambda _: self._set_material())
        self.mode.activated.connect(lambda i: state.update_settings(coefficient_mode=self.mode.itemText(i)))
        self.size.valueChanged.connect(lambda v: state.update_settings(size_mm=float(v)))
        self.resolution.valueChanged.connect(lambda v: state.update_settings(resolution=int(v)))
        self.neighbourhood.activated.connect(
            lambda i: state.update_settings(neighbourhood=int(self.neighbourhood.itemText(i)))
        )
        self.spreading.toggled.connect(
            lambda on: state.update_settings(radiance_model="spreading" if on else "paper")
        )
        self.temperature.valueChanged.connect(self._set_temperature)
        # A held slider's moves are one undo step; each one is computed as it comes (the newest request wins).
        self.temperature.sliderPressed.connect(state.history.hold)
        self.temperature.sliderReleased.connect(state.history.release)
        self._shown: tuple[Any, ...] | None = None
        state.settings_changed.connect(self._show)
        self._show(state.settings)

    def _set_temperature(self, position: int) -> None:
        temperature = temperature_at(position, self._max_temperature)
        if temperature == 0.0:
            self.state.update_settings(radiance_model="paper", temperature=0.0)
        else:
            self.state.update_settings(radiance_model="soft", temperature=temperature)

    def temperature_text(self, settings: SceneSettings) -> str:
        """The slider's value in words."""
        if settings.radiance_model == "spreading":
            return "Off: diffusion level and spreading is chosen (another model); move the slider for the soft one."
        if settings.radiance_model != "soft":
            return "T = 0: the one best path (the paper's model)"
        if settings.temperature == 0.0:
            return "T = 0: the one best path (the soft model at T = 0 is the paper's exactly)"
        return f"T = {settings.temperature:g}: every path, weighted by exp(-length / T)"

    def _set_material(self) -> None:
        primary, kind = self.preset.currentText(), self.mix.currentText()
        # The spec, not a text rebuilt from the combos, so a mix's scale and seed and a given eta are kept.
        spec = self.state.settings.material.with_presets("preset" if kind == "homogeneous" else kind, primary,
                                                         self.secondary.currentText())
        self.state.update_settings(material=spec)

    def _show(self, settings: SceneSettings) -> None:
        # A light drag changes the settings at every mouse move; only the light's fields change then.
        shown = (settings.model, settings.material, settings.coefficient_mode, settings.size_mm, settings.resolution,
                 settings.neighbourhood, settings.radiance_model, settings.backend, settings.temperature)
        if shown == self._shown:
            return
        self._shown = shown
        widgets = (self.model, self.preset, self.mix, self.secondary, self.mode, self.size, self.resolution,
                   self.neighbourhood, self.spreading, self.backend, self.temperature)
        with quiet(*widgets):
            if self.model.findText(settings.model) < 0:
                self.model.addItem(settings.model)  # a file path opened from the menu
            self.model.setCurrentText(settings.model)
            spec = settings.material
            self.preset.setCurrentText(spec.primary)
            self.mix.setCurrentText("homogeneous" if spec.kind == "preset" else spec.kind)
            self.secondary.setCurrentText(spec.secondary)
            self.secondary.setEnabled(spec.kind != "preset")
            self.mode.setCurrentText(settings.coefficient_mode)
            self.size.setValue(settings.size_mm)
            self.resolution.setValue(settings.resolution)
            self.neighbourhood.setCurrentText(str(settings.neighbourhood))
            self.spreading.setChecked(settings.radiance_model == "spreading")
            self.backend.setCurrentText(settings.backend)
            soft = settings.radiance_model == "soft"
            self.temperature.setValue(temperature_position(settings.temperature, self._max_temperature) if soft else 0)
            self.temperature_label.setText(self.temperature_text(settings))


class LightPanel(QtWidgets.QWidget):
    """Kind, direction (azimuth, elevation), distance for a point light, intensity and colour."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        form = QtWidgets.QFormLayout(self)
        self.kind = QtWidgets.QComboBox()
        self.kind.addItems(["directional", "point"])
        self.azimuth = _spin(-180.0, 180.0, 5.0, 1, "°")
        self.azimuth.setWrapping(True)
        self.azimuth.setToolTip("Around z from +x towards +y; the default camera looks along +y.")
        self.elevation = _spin(-90.0, 90.0, 5.0, 1, "°")
        self.distance = _spin(1.0, 1e5, 10.0, 1, " mm")
        self.distance.setToolTip("Distance of a point light from the object's centre.")
        self.intensity = _spin(1e-3, float(declared(Light, "intensity").maximum or 1e6), 0.1, 3)
        self.intensity.setToolTip("Irradiance of a directional light; intensity per steradian of a point light (r in mm).")
        self.colour = QtWidgets.QPushButton()
        self.colour.setToolTip("Light colour")
        form.addRow("Light", self.kind)
        form.addRow("Azimuth", self.azimuth)
        form.addRow("Elevation", self.elevation)
        form.addRow("Distance", self.distance)
        form.addRow("Intensity", self.intensity)
        form.addRow("Colour", self.colour)
        hint = QtWidgets.QLabel("Drag the yellow handle in the 3D view to move the light.")
        hint.setWordWrap(True)
        form.addRow(hint)
        self.drag_preview = QtWidgets.QCheckBox("Coarser preview while dragging")
        self.drag_preview.setToolTip("While the handle is dragged, show the scene on a grid half as fine (faster), "
                                     "and the full resolution as soon as the drag ends. Off: the full grid "
                                     "throughout.")
        self.drag_preview.setChecked(state.view.drag_preview)
        form.addRow(self.drag_preview)
        self.drag_preview.toggled.connect(lambda on: setattr(state.view, "drag_preview", bool(on)))
        state.view.events.drag_preview.connect(
            lambda on: None if self.drag_preview.isChecked() == on else self.drag_preview.setChecked(on))
        self.kind.activated.connect(lambda i: self._set_kind(self.kind.itemText(i)))
        self.azimuth.valueChanged.connect(lambda _: self._set_direction())
        self.elevation.valueChanged.connect(lambda _: self._set_direction())
        self.distance.valueChanged.connect(lambda _: self._set_direction())
        self.intensity.valueChanged.connect(lambda v: state.update_light(intensity=float(v)))
        self.colour.clicked.connect(self._pick_colour)
        self._colour_shown: tuple[float, float, float] | None = None
        # While the handle is dragged the fields follow a few times a second, with the new images (see
        # app.qt.throttle), not at every mouse move; the drag's end shows where it ended.
        self._follow = Coalescer(lambda: self._show(self.state.settings), DRAG_REDRAW_MS, self)
        state.settings_changed.connect(self._on_settings)
        state.result_changed.connect(lambda _: self._follow.request_with_result() if state.dragging else None)
        state.dragging_changed.connect(lambda dragging: None if dragging else self._show(self.state.settings))
        self._show(state.settings)

    def _on_settings(self, settings: SceneSettings) -> None:
        if self.state.dragging:
            self._follow.request(2 * DRAG_REDRAW_MS)  # in case no result comes soon (a slow resolution)
        else:
            self._show(settings)

    def _vector(self) -> tuple[float, float, float]:
        return direction_from_angles(self.azimuth.value(), self.elevation.value())

    def _set_direction(self) -> None:
        direction = self._vector()
        if self.state.settings.light.kind == "point":
            d = self.distance.value()
            self.state.update_light(position=tuple(d * c for c in direction))
        else:
            self.state.update_light(direction=direction)

    def _set_kind(self, kind: str) -> None:
        direction = self._vector()
        if kind == "point":
            # Start the point light at a few object sizes along the current direction (the mesh is centred on 0),
            # with intensity d² so the object receives about the irradiance the directional light gave it.
            d = max(self.distance.value(), 3.0 * self.state.settings.size_mm)
            self.state.update_light(kind="point", position=tuple(d * c for c in direction),
                                    intensity=float(round(d * d)))
        else:
            self.state.update_light(kind="directional", direction=direction, intensity=1.0)

    def _pick_colour(self) -> None:
        r, g, b = self.state.settings.light.colour
        scale = max(r, g, b, 1e-9)
        start = QtGui.QColor.fromRgbF(r / scale, g / scale, b / scale)
        colour = QtWidgets.QColorDialog.getColor(start, self, "Light colour")
        if colour.isValid():
            self.state.update_light(colour=(colour.redF(), colour.greenF(), colour.blueF()))

    def _show(self, settings: SceneSettings) -> None:
        light = settings.light
        if light.kind == "point":
            x, y, z = light.position
            distance = math.sqrt(x * x + y * y + z * z)
            vector: Any = light.position if distance > 0 else (1.0, 0.0, 0.0)
        else:
            distance, vector = self.distance.value(), light.direction
        azimuth, elevation = angles_from_direction(vector)
        widgets = (self.kind, self.azimuth, self.elevation, self.distance, self.intensity)
        with quiet(*widgets):
            self.kind.setCurrentText(light.kind)
            # Keep what the person typed when it already gives this direction (e.g. azimuth at the poles).
            if abs(elevation) < 89.99 and abs((self.azimuth.value() - azimuth + 180.0) % 360.0 - 180.0) > 0.05:
                self.azimuth.setValue(azimuth)
            if abs(self.elevation.value() - elevation) > 0.05:
                self.elevation.setValue(elevation)
            self.distance.setValue(distance)
            self.distance.setEnabled(light.kind == "point")
            self.intensity.setValue(light.intensity)
        if light.colour == self._colour_shown:
            return  # a style sheet costs a re-polish of the button
        self._colour_shown = light.colour
        r, g, b = light.colour
        scale = max(r, g, b, 1e-9)
        colour = QtGui.QColor.fromRgbF(r / scale, g / scale, b / scale)
        self.colour.setText(f"{r:.2f}, {g:.2f}, {b:.2f}")
        self.colour.setStyleSheet(f"background-color: {colour.name()}; color: {'black' if colour.lightness() > 128 else 'white'}")


class ViewPanel(QtWidgets.QWidget):
    """Exposure, reflection, and which layers show: surface, slices (field, channel, position), seeds."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        view = state.view
        form = QtWidgets.QFormLayout(self)
        self.exposure = _spin(*EXPOSURE_RANGE, 0.25, 2, " EV")
        self.exposure.setKeyboardTracking(True)
        self.auto_exposure = QtWidgets.QPushButton("Auto")
        self.auto_exposure.setToolTip("Map the brightest lit vertices (99th percentile) to white.")
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.exposure, 1)
        row.addWidget(self.auto_exposure)
        self.reflection = _spin(0.0, 1.0, 0.05, 2)
        self.reflection.setKeyboardTracking(True)
        self.reflection.setToolTip("Adds this fraction of unshadowed Lambertian surface reflection to the radiance.")
        self.show_surface = QtWidgets.QCheckBox("Surface")
        self.opacity = _spin(0.0, 1.0, 0.05, 2)
        self.opacity.setKeyboardTracking(True)
        self.opacity.setToolTip("See the slices inside the object through a translucent surface.")
        self.show_seeds = QtWidgets.QCheckBox("Seed glyphs")
        self.show_light = QtWidgets.QCheckBox("Light handle")
        self.show_slices = QtWidgets.QCheckBox("Slices")
        self.slice_handles = QtWidgets.QCheckBox("Slice handles")
        self.field = QtWidgets.QComboBox()
        for key, label in SLICE_FIELDS.items():
            self.field.addItem(label, key)
        self.channel = QtWidgets.QComboBox()
        self.channel.addItems(list(CHANNEL_NAMES))
        self.cmap = QtWidgets.QComboBox()
        for name in COLOUR_MAPS:
            self.cmap.addItem("the field's own" if name == "auto" else name, name)
        self.cmap.setToolTip("The slices' colour map")
        #: The slices' data range: Auto is the whole field's span; unticked, the two numbers are the colour bar's ends.
        self.slice_range = RangeEditor("slices' range")
        self.auto_range, self.range_low, self.range_high = (
            self.slice_range.auto, self.slice_range.low, self.slice_range.high)
        #: The surface: true colour (the radiance, tone mapped), or its luminance through a colour map and range.
        self.surface_colours = QtWidgets.QComboBox()
        for name in SURFACE_COLOURINGS:
            self.surface_colours.addItem("radiance (true colour)" if name == "radiance" else f"luminance, {name}", name)
        self.surface_colours.setToolTip("Colour the surface by its radiance as seen, or by its luminance "
                                        "(log scale) through a colour map")
        self.surface_range = RangeEditor("surface's luminance range")
        self.positions = []
        for _ in range(3):
            slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
            slider.setRange(0, 1000)
            self.positions.append(slider)
        layers = QtWidgets.QGridLayout()
        layers.addWidget(self.show_surface, 0, 0)
        layers.addWidget(self.show_seeds, 0, 1)
        layers.addWidget(self.show_light, 1, 0)
        layers.addWidget(self.show_slices, 1, 1)
        layers.addWidget(self.slice_handles, 2, 1)
        form.addRow("Exposure", row)
        form.addRow("Reflection", self.reflection)
        form.addRow("Surface opacity", self.opacity)
        form.addRow("Surface colours", self.surface_colours)
        form.addRow("Luminance", self.surface_range)
        form.addRow(layers)
        form.addRow("Slice field", self.field)
        form.addRow("Channel", self.channel)
        form.addRow("Colour map", self.cmap)
        form.addRow("Range", self.slice_range)
        for axis, slider in zip("xyz", self.positions, strict=False):
            form.addRow(f"Slice {axis}", slider)
        self.exposure.valueChanged.connect(lambda v: setattr(view, "exposure", float(v)))
        self.auto_exposure.clicked.connect(self._auto)
        self.reflection.valueChanged.connect(lambda v: setattr(view, "reflection", float(v)))
        self.show_surface.toggled.connect(lambda on: setattr(view, "show_surface", bool(on)))
        self.show_seeds.toggled.connect(lambda on: setattr(view, "show_seeds", bool(on)))
        self.show_light.toggled.connect(lambda on: setattr(view, "show_light_widget", bool(on)))
        self.opacity.valueChanged.connect(lambda v: setattr(view, "surface_opacity", float(v)))
        # The state makes an opaque surface see-through while slices show (AppState._see_through).
        self.show_slices.toggled.connect(lambda on: setattr(view, "show_slices", bool(on)))
        self.slice_handles.toggled.connect(lambda on: setattr(view, "slice_handles", bool(on)))
        self.field.activated.connect(lambda i: setattr(view, "slice_field", self.field.itemData(i)))
        self.channel.activated.connect(lambda i: setattr(view, "slice_channel", int(i)))
        self.cmap.activated.connect(lambda i: setattr(view, "slice_cmap", self.cmap.itemData(i)))
        self.slice_range.changed.connect(lambda chosen: setattr(view, "slice_range", chosen))
        self.surface_colours.activated.connect(
            lambda i: setattr(view, "surface_colours", self.surface_colours.itemData(i)))
        self.surface_range.changed.connect(lambda chosen: setattr(view, "surface_range", chosen))
        for editor in (self.slice_range, self.surface_range):
            editor.refused.connect(state.error.emit)
            editor.refused.connect(lambda _message: self._show())
        # The automatic range follows the field of each new result (not while the light is dragged).
        state.result_changed.connect(lambda _result: None if state.dragging else self._show_range())
        for axis, slider in enumerate(self.positions):
            slider.valueChanged.connect(lambda v, axis=axis: self._set_position(axis, v))
        view.events.connect(lambda *_: self._show())
        self._show()

    def _auto(self) -> None:
        from app.render.layers import auto_exposure

        if self.state.result is not None:
            self.state.view.exposure = round(auto_exposure(self.state.result), 2)

    def shown_range(self) -> tuple[float, float] | None:
        """The range the slices are coloured by now (the person's, else the field's span); None before a result."""
        result = self.state.result
        if result is None:
            return None
        from app.render.layers import slice_colour_range

        view = self.state.view
        return slice_colour_range(result, view.slice_field, int(view.slice_channel), view.slice_range)

    def shown_surface_range(self) -> tuple[float, float] | None:
        """The luminance range the surface is coloured by now; None before a result."""
        result = self.state.result
        if result is None:
            return None
        from app.render.layers import luminance_range

        view = self.state.view
        return view.surface_range if view.surface_range is not None else luminance_range(result)

    def _set_position(self, axis: int, value: int) -> None:
        position = list(self.state.view.slice_position)
        position[axis] = value / 1000.0
        self.state.view.slice_position = tuple(position)

    def _show(self) -> None:
        view = self.state.view
        widgets = (self.exposure, self.reflection, self.opacity, self.show_surface, self.show_seeds, self.show_light,
                   self.show_slices, self.slice_handles, self.field, self.channel, self.cmap, self.surface_colours,
                   *self.positions)
        with quiet(*widgets):
            self.exposure.setValue(view.exposure)
            self.reflection.setValue(view.reflection)
            self.opacity.setValue(view.surface_opacity)
            self.show_surface.setChecked(view.show_surface)
            self.show_seeds.setChecked(view.show_seeds)
            self.show_light.setChecked(view.show_light_widget)
            self.show_slices.setChecked(view.show_slices)
            self.slice_handles.setChecked(view.slice_handles)
            self.field.setCurrentIndex(max(0, self.field.findData(view.slice_field)))
            self.channel.setCurrentIndex(int(view.slice_channel))
            for slider, fraction in zip(self.positions, view.slice_position, strict=False):
                slider.setValue(round(fraction * 1000))
            self.cmap.setCurrentIndex(max(0, self.cmap.findData(view.slice_cmap)))
            self.surface_colours.setCurrentIndex(max(0, self.surface_colours.findData(view.surface_colours)))
            for w in (self.field, self.channel, self.slice_handles, self.cmap, *self.positions):
                w.setEnabled(view.show_slices)
        self._show_range()

    def _show_range(self) -> None:
        view = self.state.view
        # Only what is shown: the automatic ranges are reductions over the grid or the mesh.
        self.slice_range.show_range(view.slice_range, self.shown_range() if view.show_slices else None,
                                    view.show_slices)
        mapped = view.surface_colours != "radiance"
        self.surface_range.show_range(view.surface_range, self.shown_surface_range() if mapped else None, mapped)


class FrontPanel(QtWidgets.QGroupBox):
    """The shortest-path front: on/off, the threshold t, Play/Pause and how much of the object it has reached.

    The front is the set of voxels with D <= t in the slice channel: what Dijkstra had settled when its queue
    reached t. Play (driven by :class:`app.qt.bridge.FrontPlayer`) sweeps t from 0 to the largest D.
    """

    #: Slider steps from t = 0 to the largest finite D.
    STEPS = 1000

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Front", parent)
        self.state = state
        front = state.front
        form = QtWidgets.QFormLayout(self)
        self.show_front = QtWidgets.QCheckBox("Shortest-path front")
        self.show_front.setToolTip(
            "Show the voxels the shortest paths reach within optical depth t (D <= t in the slice channel): "
            "what Dijkstra had settled when its queue reached t. The pink surface is D = t."
        )
        self.play = QtWidgets.QPushButton("Play")
        self.play.setToolTip(f"Grow the front from the seeds to the largest D in {FRONT_PLAY_S:g} s.")
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.show_front, 1)
        row.addWidget(self.play)
        self.threshold = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.threshold.setRange(0, self.STEPS)
        self.threshold.setToolTip("The optical depth t the front has reached, from 0 to the largest D.")
        self.label = QtWidgets.QLabel()
        self.label.setWordWrap(True)
        form.addRow(row)
        form.addRow("t", self.threshold)
        form.addRow(self.label)
        self.show_front.toggled.connect(self._set_enabled)
        self.threshold.valueChanged.connect(self._set_depth)
        self.play.clicked.connect(self._toggle_play)
        front.events.connect(lambda *_: self._show())
        # Each new result has a new largest D. While the light is dragged, the label follows a few times a second
        # if the front is shown, and once at the drag's end if not (a label that changes relays out every dock).
        self._follow = Coalescer(self._show, DRAG_REDRAW_MS, self)
        state.result_changed.connect(self._on_result)
        state.view.events.slice_channel.connect(lambda _: self._show())
        self._show()

    def _on_result(self, _: object) -> None:
        if not self.state.dragging:
            self._show()
        elif self.state.front.enabled:
            self._follow.request_with_result()

    def _see_through(self) -> None:
        # The front lies inside the object: an opaque surface would hide it.
        if self.state.view.surface_opacity >= 1.0:
            self.state.view.surface_opacity = 0.25

    def _set_enabled(self, on: bool) -> None:
        self.state.front.enabled = bool(on)  # the state makes an opaque surface see-through while the front shows

    def _toggle_play(self) -> None:
        front = self.state.front
        if not front.playing:
            self._see_through()
        front.playing = not front.playing

    def _set_depth(self, value: int) -> None:
        self.state.front.depth = value / self.STEPS * self.state.front_limit()

    def text(self) -> str:
        """The label's line: t, its range and channel, and the fraction of occupied voxels reached."""
        front, limit = self.state.front, self.state.front_limit()
        if self.state.result is None:
            return "t: waiting for the first result"
        channel = CHANNEL_NAMES[self.state.front_channel]
        return (f"t = {front.depth:.4g} of {limit:.4g} ({channel} D); "
                f"reached {100.0 * self.state.front_fraction():.1f}% of the voxels")

    def _show(self) -> None:
        front, limit = self.state.front, self.state.front_limit()
        with quiet(self.show_front, self.threshold):
            self.show_front.setChecked(front.enabled)
            self.threshold.setValue(round(front.depth / limit * self.STEPS) if limit > 0 else 0)
        self.threshold.setEnabled(limit > 0)
        self.play.setEnabled(limit > 0)
        self.play.setText("Pause" if front.playing else "Play")
        self.label.setText(self.text())
