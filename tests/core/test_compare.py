"""compare(), the metrics after the best scale, the PNG panel, the JSON and the CLI entry, with made-up methods."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sss_core import plugins
from sss_core.analysis.metrics import best_scale, comparison_metrics, vertex_area_weights
from sss_core.commands.cli import main
from sss_core.compare import (
    compare,
    difference_maps,
    format_comparison,
    parse_method_options,
    write_comparison_json,
    write_panel,
)
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.geometry.raster import render_linear_image
from sss_core.pipeline import Pipeline
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.warnings import SSSWarning


class Scaled:
    """The project's result times a constant, with optional noise: a method whose answer is known."""

    label = "scaled dijkstra"

    def __init__(self, name: str, factor: float, *, noise: float = 0.0) -> None:
        self.name, self.factor, self.noise = name, factor, noise

    def estimate(self, scene: SceneResult, *, camera: Any = None, options: Any = None,
                 progress: Any = None) -> MethodEstimate:
        values = self.factor * scene.vertex_radiance
        if self.noise:
            values = values * np.exp(np.random.default_rng(1).normal(0.0, self.noise, values.shape))
        if progress is not None:
            progress(0.5, "halfway")
        return MethodEstimate(vertex_radiance=values, timings_ms={"work": 1.0}, info={"factor": self.factor})


class ImageReference:
    """A reference that, like a path tracer, answers with an image seen by the camera."""

    name = "image-ref"
    label = "an image reference"

    def estimate(self, scene: SceneResult, *, camera: Any = None, options: Any = None,
                 progress: Any = None) -> MethodEstimate:
        image, _ = render_linear_image(scene.mesh, 3.0 * scene.vertex_radiance, camera, 64, 48)
        return MethodEstimate(vertex_radiance=np.zeros_like(scene.vertex_radiance), image=image)


class Crashing:
    name = "crashing"
    label = "a method with a bug"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        raise ZeroDivisionError("oops")


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    from sss_core.lighting.light import Light

    # Lit from the left (-x): a side-lit sphere, half of it dark.
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64,
                                           light=Light(direction=(-1.0, 0.0, 0.0))))


def test_best_scale_and_metrics_on_known_numbers() -> None:
    reference = np.array([[4.0, 4.0, 4.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    assert best_scale(reference / 2.0, reference) == pytest.approx(2.0)
    off = np.array([[4.0, 4.0, 4.0], [2.0, 2.0, 2.0], [0.0, 0.0, 0.0]])
    metrics = comparison_metrics(off, reference)
    # s = (16 + 2) / (16 + 4) per channel; residual and norm by hand.
    scale = 18.0 / 20.0
    expected = np.sqrt(((scale * 4 - 4) ** 2 + (scale * 2 - 1) ** 2) / (16 + 1))
    assert metrics["scale"] == pytest.approx(scale)
    assert metrics["relative_rmse"] == pytest.approx(expected)
    weighted = comparison_metrics(off, reference, weights=np.array([1.0, 0.0, 0.0]))
    assert weighted["scale"] == pytest.approx(1.0) and weighted["relative_rmse"] == pytest.approx(0.0)
    with pytest.raises(SSSInputError, match="same"):
        comparison_metrics(off, reference[:2])


def test_vertex_area_weights_sum_to_the_surface_area(scene: SceneResult) -> None:
    tri = scene.mesh.vertices[scene.mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    assert vertex_area_weights(scene.mesh).sum() == pytest.approx(area)


def test_a_scaled_method_matches_after_the_best_scale(scene: SceneResult) -> None:
    seen: list[tuple[float, str]] = []
    result = compare(scene, ["dijkstra", Scaled("double", 2.0)], reference="double",
                     progress=lambda f, m: seen.append((f, m)))
    metrics = result.results["dijkstra"].metrics
    assert result.reference == "double" and result.space == "vertex"
    assert result.results["double"].metrics is None
    assert metrics is not None
    assert metrics["scale"] == pytest.approx(2.0)
    assert metrics["relative_rmse"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["correlation_log_luminance"] == pytest.approx(1.0)
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert any(m == "double: halfway" for _, m in seen)


def test_the_reference_defaults_to_the_first_method_that_is_not_the_one_under_test(scene: SceneResult) -> None:
    result = compare(scene, ["dijkstra", Scaled("noisy", 1.0, noise=0.3)])
    assert result.reference == "noisy"
    metrics = result.results["dijkstra"].metrics
    assert metrics is not None and 0.05 < metrics["relative_rmse"] < 0.6
    assert 0.5 < metrics["correlation_log_luminance"] < 0.999


def test_an_image_reference_moves_the_metrics_to_image_space(scene: SceneResult) -> None:
    camera = default_camera(scene.mesh)
    result = compare(scene, ["dijkstra", ImageReference()], reference="image-ref", camera=camera)
    metrics = result.results["dijkstra"].metrics
    assert result.space == "image" and metrics is not None
    assert metrics["scale"] == pytest.approx(3.0)
    assert metrics["relative_rmse"] == pytest.approx(0.0, abs=1e-9)
    _, mask = render_linear_image(scene.mesh, scene.vertex_radiance, camera, 64, 48)
    assert metrics["samples"] == mask.sum()
    # The reference's per-vertex values (zeros here, as for hidden vertices of a path tracer) are not compared.
    assert not any(key.startswith("vertex_") for key in metrics)


def test_a_crashing_method_is_left_out_with_a_warning(scene: SceneResult) -> None:
    with pytest.warns(SSSWarning, match="'crashing' failed and is left out: ZeroDivisionError"):
        result = compare(scene, ["dijkstra", Scaled("ref", 1.0), Crashing()], reference="ref")
    assert list(result.results) == ["dijkstra", "ref"] and "crashing" in result.skipped
    with pytest.raises(SSSInputError, match="reference method 'crashing' failed"):
        compare(scene, ["dijkstra", Crashing()])


def test_a_plugin_that_fails_to_load_is_left_out(scene: SceneResult, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken() -> Any:
        raise ImportError("no module named mitsuba")

    monkeypatch.setattr(plugins, "_registered", {"broken": broken})
    monkeypatch.setattr(plugins, "_instances", {})
    with pytest.warns(SSSWarning, match="'broken'.*failed to load"):
        result = compare(scene, ["dijkstra", Scaled("ref", 1.0), "broken"], reference="ref")
    assert list(result.skipped) == ["broken"] and "ImportError: no module named mitsuba" in result.skipped["broken"]


@pytest.mark.parametrize(
    ("methods", "kwargs", "message"),
    [
        ([], {}, "Name at least one comparison method"),
        (["dijkstra", "no-such-method"], {}, "Unknown comparison method 'no-such-method'"),
        (["dijkstra", "dijkstra"], {}, "named once"),
        (["dijkstra"], {"options": {"tet-diffusion": {"eta": 1.3}}}, "not being compared"),
        (["dijkstra"], {"reference": "nope"}, "Unknown comparison method 'nope'"),
        ([object()], {}, "neither a method name nor"),
    ],
)
def test_bad_input_is_one_sentence(scene: SceneResult, methods: list[Any], kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(SSSInputError, match=message):
        compare(scene, methods, **kwargs)


def test_the_panel_and_the_json(scene: SceneResult, tmp_path: Path) -> None:
    import matplotlib.image

    result = compare(scene, ["dijkstra", Scaled("noisy", 0.5, noise=0.2)])
    panel = write_panel(result, tmp_path / "panel.png", width=120, height=90)
    pixels = matplotlib.image.imread(panel)
    assert pixels.ndim == 3 and pixels.shape[1] >= 2 * 120
    document = json.loads(write_comparison_json(result, tmp_path / "compare.json").read_text())
    assert document["reference"] == "noisy"
    assert document["methods"]["dijkstra"]["metrics"]["scale"] == pytest.approx(result.results["dijkstra"].metrics["scale"])
    assert document["methods"]["noisy"]["info"] == {"factor": 0.5}
    assert "dijkstra" in format_comparison(result)
    with pytest.raises(SSSInputError, match="PNG"):
        write_panel(result, tmp_path / "panel.jpg")
    with pytest.raises(SSSInputError, match="does not exist"):
        write_comparison_json(result, tmp_path / "missing" / "compare.json")


def test_method_options_from_the_command_line() -> None:
    assert parse_method_options(["a.x=1", "a.y=true", "b.z=text"]) == {"a": {"x": 1, "y": True}, "b": {"z": "text"}}
    with pytest.raises(SSSInputError, match="METHOD.OPTION=VALUE"):
        parse_method_options(["eta=1.3"])


def test_run_compare_end_to_end(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(plugins, "_registered", {"half": lambda: Scaled("half", 0.5)})
    monkeypatch.setattr(plugins, "_instances", {})
    code = main([
        "compare", "--model", "sphere", "--size-mm", "20", "--resolution", "16", "--shadow-map", "64",
        "--method", "half", "--width", "80", "--height", "60", "--out", str(tmp_path / "c.png"),
        "--json", str(tmp_path / "c.json"),
    ])
    assert code == 0
    document = json.loads((tmp_path / "c.json").read_text())
    assert document["reference"] == "half" and document["methods"]["dijkstra"]["metrics"]["scale"] == pytest.approx(0.5)
    assert {"scene", "panel", "total", "method_half"} <= set(document["timings_ms"])
    assert (tmp_path / "c.png").is_file()
    assert "half" in capsys.readouterr().out


class ScaledWithVolume(Scaled):
    def estimate(self, scene: SceneResult, **kwargs: Any) -> MethodEstimate:
        base = super().estimate(scene, **kwargs)
        return MethodEstimate(vertex_radiance=base.vertex_radiance, volume_radiance=self.factor * scene.radiance)


def test_difference_maps_on_the_surface_and_in_the_volume(scene: SceneResult) -> None:
    result = compare(scene, ["dijkstra", ScaledWithVolume("triple", 3.0)])
    surface, volume = difference_maps(result, "dijkstra")
    np.testing.assert_allclose(surface, 0.0, atol=1e-9)
    assert volume is not None and volume.shape == scene.grid.shape
    reached = scene.grid.occupancy & (scene.radiance[..., 1] > 0)
    np.testing.assert_allclose(volume[reached], 0.0, atol=1e-9)
    assert np.isnan(volume[~scene.grid.occupancy]).all()
    raw_surface, raw_volume = difference_maps(result, "dijkstra", scaled=False)
    np.testing.assert_allclose(raw_surface[scene.vertex_radiance[:, 1] > 0], -np.log2(3.0), atol=1e-9)
    assert raw_volume is not None
    np.testing.assert_allclose(raw_volume[reached], -np.log2(3.0), atol=1e-9)
    no_volume = compare(scene, ["dijkstra", Scaled("plain", 3.0)])
    assert difference_maps(no_volume, "dijkstra")[1] is None
    with pytest.raises(SSSInputError, match="not in this comparison"):
        difference_maps(result, "nope")


def test_the_report_writes_the_camera_s_own_dict_and_keeps_an_old_file_on_failure(
        scene: SceneResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sss_core.geometry.camera import Camera

    camera = default_camera(scene.mesh, azimuth=30.0)
    result = compare(scene, ["dijkstra", Scaled("double", 2.0)], camera=camera)
    target = write_comparison_json(result, tmp_path / "compare.json")
    assert Camera.from_dict(json.loads(target.read_text())["camera"]) == camera
    panel = write_panel(result, tmp_path / "panel.png", width=40, height=30)
    old_json, old_panel = target.read_bytes(), panel.read_bytes()

    import matplotlib.figure

    def failing_savefig(self: Any, *args: Any, **kwargs: Any) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", failing_savefig)
    with pytest.raises(SSSInputError, match="disk is full"):
        write_panel(result, panel, width=40, height=30)

    def failing_fsync(fd: int) -> None:  # the JSON is written, then the disk fills before it is synced
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("os.fsync", failing_fsync)
    with pytest.raises(SSSInputError, match="disk is full"):
        write_comparison_json(result, target)
    assert target.read_bytes() == old_json and panel.read_bytes() == old_panel
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare.json", "panel.png"]  # no temporary left


def test_every_comparison_reports_the_contrast_of_each_method_and_the_reference(scene: SceneResult,
                                                                                   tmp_path: Path) -> None:
    from sss_core.analysis.metrics import contrast_stops

    result = compare(scene, ["dijkstra", Scaled("double", 2.0), Scaled("noisy", 1.0, noise=0.5)], reference="double")
    weights = vertex_area_weights(scene.mesh)
    expected = contrast_stops(scene.vertex_radiance, weights=weights)
    assert expected > 0.5  # a lit sphere is not flat
    # Scale does not change contrast; noise spreads the luminance and adds stops.
    assert result.results["dijkstra"].contrast_stops == pytest.approx(expected)
    assert result.results["double"].contrast_stops == pytest.approx(expected)
    assert result.results["noisy"].contrast_stops > expected + 0.5
    document = json.loads(write_comparison_json(result, tmp_path / "c.json").read_text())
    assert document["reference_contrast_stops"] == pytest.approx(expected)
    assert {name: m["contrast_stops"] for name, m in document["methods"].items()} == pytest.approx(
        {name: r.contrast_stops for name, r in result.results.items()})
    assert "contrast" in format_comparison(result)


def test_contrast_in_image_space_is_taken_on_the_objects_pixels(scene: SceneResult) -> None:
    from sss_core.analysis.metrics import contrast_stops

    camera = default_camera(scene.mesh)
    result = compare(scene, ["dijkstra", ImageReference()], reference="image-ref", camera=camera)
    image, mask = render_linear_image(scene.mesh, 3.0 * scene.vertex_radiance, camera, 64, 48)
    assert result.results["image-ref"].contrast_stops == pytest.approx(contrast_stops(image[mask]))
    assert result.results["dijkstra"].contrast_stops == pytest.approx(contrast_stops(image[mask]))
    alone = compare(scene, [ImageReference()], reference="image-ref", camera=camera)
    assert alone.results["image-ref"].contrast_stops == pytest.approx(contrast_stops(image[mask]))


class RoundingNegative(Scaled):
    """The scene's radiance with one vertex at -1e-25, as Mitsuba's grid media give: rounding, not light."""

    def estimate(self, scene: SceneResult, **kwargs: Any) -> MethodEstimate:
        values = np.array(scene.vertex_radiance, dtype=np.float64)
        values[int(np.argmax(vertex_area_weights(scene.mesh)))] = -1e-25
        return MethodEstimate(vertex_radiance=values)


def test_a_reference_negative_by_rounding_only_is_measured(scene: SceneResult) -> None:
    result = compare(scene, ["dijkstra", RoundingNegative("rounded", 1.0)], reference="rounded")
    assert result.results["dijkstra"].metrics is not None
    assert result.results["dijkstra"].metrics["relative_rmse"] < 0.05
    assert np.isfinite(result.results["rounded"].contrast_stops)
