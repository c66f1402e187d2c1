"""The noise-aware contrast: percentiles picked in one half of a noisy estimate and read in the other.

Synthetic images with a seeded generator and a known truth, so that each figure has an exact answer: the plain
contrast of the noisy mean inflates, the cross-validated one stays at the truth's; on a noiseless image the two
agree. And a comparison whose reference gives two halves, as the path tracer does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sss_core.analysis.metrics import (
    NOISE_AWARE_NOISE_LIMITS,
    contrast_stops,
    noise_aware_contrast_noise,
    noise_aware_contrast_stops,
)
from sss_core.compare import compare
from sss_core.compare.result import contrast_within
from sss_core.compare.suite_table import comparison_table, summarize_rows
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.geometry.raster import render_linear_image
from sss_core.pipeline import Pipeline
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.warnings import SSSWarning


def _dark_half_and_ramp(count: int = 4000) -> np.ndarray:
    """Half the samples at one dark level (the far side of a back-lit body), half rising 8 stops: 7.2 stops."""
    return np.concatenate([np.full(count // 2, 1.0), np.geomspace(1.0, 256.0, count - count // 2)])


def _halves(truth: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two independent gamma-noised halves of ``truth``: relative noise 1/sqrt(2 truth) each, of their mean
    1/(2 sqrt(truth)), so 0.5 in the dark pixels and less where brighter, as a path tracer's."""
    rng = np.random.default_rng(seed)
    return rng.gamma(2.0 * truth, 0.5), rng.gamma(2.0 * truth, 0.5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_heavy_noise_inflates_the_plain_contrast_by_more_than_a_stop_but_not_the_noise_aware_one(seed: int) -> None:
    truth = _dark_half_and_ramp()
    exact = contrast_stops(truth)
    assert exact == pytest.approx(7.2, abs=0.05)
    a, b = _halves(truth, seed)
    mean = (a + b) / 2.0
    assert contrast_stops(mean) > exact + 1.0
    assert noise_aware_contrast_stops(a, b) == pytest.approx(exact, abs=0.3)
    # RGB halves (a grey body) give the same as their luminance.
    assert noise_aware_contrast_stops(np.repeat(a[:, None], 3, 1), np.repeat(b[:, None], 3, 1)) == pytest.approx(
        noise_aware_contrast_stops(a, b))


@pytest.mark.parametrize("truth", [
    np.geomspace(1.0, 512.0, 2001),  # 9 stops spread evenly in log
    _dark_half_and_ramp(),
    2.0 ** np.random.default_rng(5).normal(0.0, 2.0, 3000),  # log-normal, about 6.6 stops
])
def test_on_a_noiseless_image_it_is_the_plain_contrast(truth: np.ndarray) -> None:
    # Exactly: the picking half's own quantile over its mean on the band undoes the band's curvature.
    assert noise_aware_contrast_stops(truth, truth) == pytest.approx(contrast_stops(truth), abs=1e-9)
    # The band's mean alone would not be: on a steep end (a lit rim) it reads high.
    steep = 2.0 ** -np.random.default_rng(6).exponential(1.5, 3000)
    assert noise_aware_contrast_stops(steep, steep) == pytest.approx(contrast_stops(steep), abs=1e-9)


def test_the_floor_and_weights_are_those_of_the_plain_contrast() -> None:
    unlit = np.concatenate([np.zeros(300), np.geomspace(1.0, 64.0, 700)])
    # A third of the samples black: the 5th percentile is the floor, 1e-4 of the brightest, either way.
    assert noise_aware_contrast_stops(unlit, unlit) == pytest.approx(contrast_stops(unlit), abs=1e-9)
    weights = np.where(np.arange(1000) < 300, 0.0, 1.0)  # the black ones weigh nothing: the ramp's 6 stops
    assert noise_aware_contrast_stops(unlit, unlit, weights=weights) == pytest.approx(
        contrast_stops(unlit, weights=weights), abs=1e-9)
    assert noise_aware_contrast_stops(np.zeros(10), np.zeros(10)) == 0.0


@pytest.mark.parametrize(("a", "b", "options", "match"), [
    (np.ones(5), np.ones(6), {}, "same samples"),
    (np.ones((5, 2)), np.ones((5, 2)), {}, "half has shape"),
    (np.ones(5), np.ones(5), {"weights": -np.ones(5)}, "finite non-negative"),
    (np.ones(5), np.ones(5), {"floor": 0.0}, "positive fraction"),
    (np.full(5, np.nan), np.ones(5), {}, "no finite samples"),
])
def test_bad_halves_are_one_sentence(a: np.ndarray, b: np.ndarray, options: dict[str, Any], match: str) -> None:
    with pytest.raises(SSSInputError, match=match):
        noise_aware_contrast_stops(a, b, **options)


class HalvesReference:
    """An image reference with two independent halves: the scene's image times gamma noise (seeded), per half.

    The noise falls with brightness as a path tracer's does: relative 0.5 per half at the 5th percentile of
    luminance, 0.5 sqrt(L5 / L) elsewhere; ``constant`` makes it that much everywhere, bright pixels too.
    ``unlit`` blacks out that fraction of the darkest pixels in both halves, as a path tracer leaves pixels no
    sample lit; ``halves_shape`` gives halves of a wrong shape.
    """

    name = "halves-ref"
    label = "a reference with two noisy halves"

    def __init__(self, unlit: float = 0.0, constant: float | None = None,
                 halves_shape: tuple[int, ...] | None = None) -> None:
        self.unlit, self.constant, self.halves_shape = unlit, constant, halves_shape

    def estimate(self, scene: SceneResult, *, camera: Any = None, options: Any = None,
                 progress: Any = None) -> MethodEstimate:
        truth, mask = render_linear_image(scene.mesh, scene.vertex_radiance, camera, 64, 48)
        lum = truth.sum(axis=2)
        dark = float(np.quantile(lum[mask], 0.05))
        relative = (np.full(lum.shape, self.constant) if self.constant is not None
                    else 0.5 * np.sqrt(dark / np.maximum(lum, dark)))
        shape = 1.0 / relative**2
        rng = np.random.default_rng(11)
        # The same factor in every channel, as the path tracer's shared random numbers give.
        halves = np.stack([truth * (rng.gamma(shape, 1.0 / shape))[..., None] for _ in range(2)])
        if self.unlit:
            halves[:, mask & (lum <= np.quantile(lum[mask], self.unlit))] = 0.0
        image = halves.mean(axis=0)
        variance = (relative[..., None] * truth) ** 2 / 2.0
        if self.halves_shape is not None:
            halves = np.ones(self.halves_shape)
        return MethodEstimate(vertex_radiance=np.zeros_like(scene.vertex_radiance), image=image,
                              image_variance=variance, image_halves=halves)


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64))


def test_a_reference_with_halves_is_judged_by_its_noise_aware_contrast(scene: SceneResult) -> None:
    camera = default_camera(scene.mesh)
    result = compare(scene, ["dijkstra", HalvesReference()], reference="halves-ref", camera=camera)
    reference, dijkstra = result.results["halves-ref"], result.results["dijkstra"]
    # dijkstra is the truth here: the reference's noise-aware contrast is its contrast, the plain one more.
    truth = dijkstra.contrast_stops
    assert reference.contrast_stops_noise_aware == pytest.approx(truth, abs=0.3)
    assert reference.contrast_stops > truth + 0.3
    assert reference.compared_contrast_stops == reference.contrast_stops_noise_aware
    # The plain contrast is flagged by its noise, the noise-aware one is resolved: trusted.
    assert reference.contrast_noise is not None and reference.contrast_noise > 0.2
    halves = reference.contrast_noise_halves
    assert halves is not None and halves[0] <= NOISE_AWARE_NOISE_LIMITS[0] and halves[1] <= NOISE_AWARE_NOISE_LIMITS[1]
    assert reference.contrast_trusted
    assert dijkstra.contrast_stops_noise_aware is None and dijkstra.compared_contrast_stops == truth
    document = result.to_dict()
    assert document["methods"]["halves-ref"]["contrast_stops_noise_aware"] == pytest.approx(
        reference.contrast_stops_noise_aware)
    assert document["reference_contrast_stops_noise_aware"] == pytest.approx(reference.contrast_stops_noise_aware)
    assert document["reference_contrast_trusted"] is True
    # The suite's contrast gap is taken against the noise-aware figure: about 0 for the truth, not −(inflation).
    rows = comparison_table(result)
    summary = summarize_rows([{**row, "scene": row["scene"] + ", back-lit"} for row in rows])
    assert summary[0]["method"] == "dijkstra" and summary[0]["contrast_scenes"] == 1
    assert summary[0]["median_back_lit_contrast_gap_stops"] == pytest.approx(0.0, abs=0.3)
    assert document["methods"]["dijkstra"]["contrast_within_1_stop"] is True and rows[0]["contrast_within_1_stop"]
    assert summary[0]["contrast_judged_scenes"] == summary[0]["contrast_within_1_stop_scenes"] == 1


@pytest.mark.parametrize("reference", [HalvesReference(unlit=0.2), HalvesReference(constant=0.7)],
                         ids=["unlit dark pixels", "heavy noise at the bright end too"])
def test_a_reference_whose_percentiles_are_not_resolved_is_flagged_even_noise_aware(
        scene: SceneResult, reference: HalvesReference) -> None:
    result = compare(scene, ["dijkstra", reference], reference="halves-ref", camera=default_camera(scene.mesh))
    mine = result.results["halves-ref"]
    assert mine.contrast_stops_noise_aware is not None
    # A fifth of the pixels black in both halves: the 5th percentile is the floor's. Or noise that shuffles the
    # ranking at the bright end too, where the picked pixels become a mixture.
    halves = mine.contrast_noise_halves
    assert halves is not None and (halves[0] > NOISE_AWARE_NOISE_LIMITS[0] or halves[1] > NOISE_AWARE_NOISE_LIMITS[1])
    assert not mine.contrast_trusted and result.to_dict()["reference_contrast_trusted"] is False
    summary = summarize_rows(comparison_table(result))
    assert summary[0]["contrast_scenes"] == 0 and summary[0]["median_contrast_gap_stops"] is None


def test_the_halves_noise_is_that_of_the_picked_samples_and_1_where_they_are_unlit() -> None:
    truth = _dark_half_and_ramp()
    a, b = _halves(truth, 0)
    low, high = noise_aware_contrast_noise(a, b, truth / 4.0)  # the mean's variance: (1 / (2 sqrt(truth)))² truth²
    # Each half's relative noise is 1/sqrt(2 truth): 0.71 in the dark plateau, 1/sqrt(2·256 · 2^-0.4) at the top.
    assert low == pytest.approx(np.sqrt(0.5), rel=0.1) and high == pytest.approx(0.051, rel=0.2)
    unlit = np.concatenate([np.zeros(400), truth])
    assert noise_aware_contrast_noise(unlit, unlit, np.zeros(len(unlit)))[0] == 1.0
    with pytest.raises(SSSInputError, match="variance must have the halves' shape"):
        noise_aware_contrast_noise(a, b, np.ones(3))


def test_halves_of_the_wrong_shape_leave_the_method_out(scene: SceneResult) -> None:
    with pytest.warns(SSSWarning, match="image_halves has shape"):
        result = compare(scene, ["dijkstra", HalvesReference(halves_shape=(2, 4, 4, 3))], reference="dijkstra",
                         camera=default_camera(scene.mesh))
    assert "image_halves has shape (2, 4, 4, 3)" in result.skipped["halves-ref"]


@pytest.mark.parametrize(("stops", "trusted", "expected"), [
    (7.4, True, True), (8.6, True, False),  # a trusted noise-aware contrast of 7.5 is the truth
    (8.2, False, True),  # within a stop of both ends of the bracket [7.5, 8.7]: of the truth too
    (9.9, False, False), (6.3, False, False),  # more than a stop beyond the bracket
    (6.9, False, None), (9.3, False, None),  # within a stop of one end only: undecided
])
def test_an_untrusted_reference_still_decides_the_contrast_goal_by_its_bracket(stops: float, trusted: bool,
                                                                             expected: bool | None) -> None:
    assert contrast_within(stops, reference_stops=8.7, reference_noise_aware=7.5,
                           reference_trusted=trusted) is expected


def test_without_halves_an_untrusted_plain_contrast_is_only_an_upper_bound() -> None:
    assert contrast_within(9.9, reference_stops=8.7, reference_noise_aware=None, reference_trusted=False) is False
    assert contrast_within(4.0, reference_stops=8.7, reference_noise_aware=None, reference_trusted=False) is None
    assert contrast_within(8.0, reference_stops=8.7, reference_noise_aware=None, reference_trusted=True) is True
    assert contrast_within(None, reference_stops=8.7, reference_noise_aware=None, reference_trusted=True) is None
