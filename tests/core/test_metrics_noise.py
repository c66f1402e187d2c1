"""Metrics that carry a noisy reference's noise: the debiased rRMSE, the relative noise, the contrast's trust.

Synthetic numbers with a seeded generator and known variances, so each figure has an exact expectation; and
one comparison whose image reference reports its variance, as the path tracer does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sss_core.analysis.metrics import CONTRAST_NOISE_LIMIT, comparison_metrics, contrast_noise, relative_noise
from sss_core.compare import compare
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.geometry.raster import render_linear_image
from sss_core.pipeline import Pipeline
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.warnings import SSSWarning


def _noisy(truth: np.ndarray, sd: np.ndarray, seed: int) -> np.ndarray:
    return truth + np.random.default_rng(seed).normal(size=truth.shape) * sd


def test_the_debiased_rmse_takes_out_exactly_the_noise_given() -> None:
    truth = np.random.default_rng(0).uniform(1.0, 2.0, (20000, 3))
    sd = 0.1 * truth
    reference, estimate = _noisy(truth, sd, 1), _noisy(truth, sd, 2)
    noise = relative_noise(reference, sd**2)
    assert noise == pytest.approx(0.1, rel=0.02)
    both = comparison_metrics(estimate, reference, reference_variance=sd**2, estimate_variance=sd**2)
    assert both["relative_rmse"] == pytest.approx(np.sqrt(2.0) * 0.1, rel=0.03)  # raw: both noises
    assert both["relative_rmse_debiased"] < 0.03  # a perfect method once both are out
    only_reference = comparison_metrics(estimate, reference, reference_variance=sd**2)
    assert only_reference["relative_rmse_debiased"] == pytest.approx(0.1, rel=0.05)  # its own noise stays
    # A method 10 % too bright on half the samples: the debiased figure finds that error under the noise.
    biased = np.where(np.arange(len(truth))[:, None] % 2 == 0, 1.1 * truth, truth)
    exact = comparison_metrics(biased, truth)["relative_rmse"]
    found = comparison_metrics(biased, reference, reference_variance=sd**2)
    assert found["relative_rmse"] > 1.3 * exact  # raw: inflated by the reference's noise
    assert found["relative_rmse_debiased"] == pytest.approx(exact, rel=0.05)
    # Without variances it is the raw figure.
    plain = comparison_metrics(biased, reference)
    assert plain["relative_rmse_debiased"] == pytest.approx(plain["relative_rmse"])


@pytest.mark.parametrize(("variance", "match"), [
    (np.ones((5, 2)), "variance must have the shape"),
    (-np.ones((5, 3)), "finite and non-negative"),
    (np.full((5, 3), np.nan), "finite and non-negative"),
])
def test_a_bad_variance_is_one_sentence(variance: np.ndarray, match: str) -> None:
    values = np.ones((5, 3))
    with pytest.raises(SSSInputError, match=match):
        comparison_metrics(values, values, reference_variance=variance)


def test_contrast_noise_flags_dark_percentiles_that_noise_inflates() -> None:
    grey = np.geomspace(1.0, 1024.0, 200)
    assert contrast_noise(grey, (0.05 * grey) ** 2) == pytest.approx(0.05)
    # The same image with the dark quarter at 50 % noise: its 5th percentile is not to be trusted, the bright end is.
    sd = np.where(grey < 6.0, 0.5 * grey, 0.05 * grey)
    assert contrast_noise(grey, sd**2) == pytest.approx(0.5) and contrast_noise(grey, sd**2) > CONTRAST_NOISE_LIMIT
    # A dark end at the floor is no measurement at all, whatever its variance says.
    floored = np.concatenate([np.zeros(40), grey])
    assert contrast_noise(floored, np.concatenate([np.zeros(40), (0.01 * grey) ** 2])) == 1.0


class NoisyImageReference:
    """An image reference that reports its variance: the scene's image times 1 + 0.6 u (u uniform in ±1, seeded)."""

    name = "noisy-ref"
    label = "a noisy image reference"

    def __init__(self, variance_shape: tuple[int, ...] | None = None, negative: bool = False) -> None:
        self.variance_shape, self.negative = variance_shape, negative

    def estimate(self, scene: SceneResult, *, camera: Any = None, options: Any = None,
                 progress: Any = None) -> MethodEstimate:
        truth, _ = render_linear_image(scene.mesh, scene.vertex_radiance, camera, 64, 48)
        # The same factor in every channel, as the path tracer's shared random numbers give: 35 % noise per pixel.
        u = np.random.default_rng(3).uniform(-1.0, 1.0, truth.shape[:2])[..., None]
        image = truth * (1.0 + 0.6 * u)
        variance = (0.6 * truth) ** 2 / 3.0 if self.variance_shape is None else np.ones(self.variance_shape)
        if self.negative:
            variance = -variance
        return MethodEstimate(vertex_radiance=np.zeros_like(scene.vertex_radiance), image=image,
                              image_variance=variance)


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64))


def test_a_comparison_reports_its_references_noise_and_flags_its_contrast(scene: SceneResult) -> None:
    camera = default_camera(scene.mesh)
    result = compare(scene, ["dijkstra", NoisyImageReference()], reference="noisy-ref", camera=camera)
    reference = result.results["noisy-ref"]
    _, mask = render_linear_image(scene.mesh, scene.vertex_radiance, camera, 64, 48)
    assert reference.estimate.image is not None and reference.estimate.image_variance is not None
    assert result.reference_relative_noise == pytest.approx(relative_noise(reference.estimate.image[mask],
                                                                           reference.estimate.image_variance[mask]))
    assert 0.25 < result.reference_relative_noise < 0.45  # 0.6 / sqrt(3) on every pixel
    # At its percentiles the pixels are those the noise made darkest or brightest: at least the noise, flagged.
    assert reference.contrast_noise is not None and reference.contrast_noise > 0.3 and not reference.contrast_trusted
    assert result.results["dijkstra"].contrast_noise is None and result.results["dijkstra"].contrast_trusted
    # dijkstra is the truth here: its raw figure is the reference's noise, the debiased one about 0.
    metrics = result.results["dijkstra"].metrics
    assert metrics is not None and metrics["relative_rmse"] == pytest.approx(result.reference_relative_noise, rel=0.15)
    assert metrics["relative_rmse_debiased"] < 0.3 * metrics["relative_rmse"]
    document = result.to_dict()
    assert document["reference_contrast_trusted"] is False
    assert document["reference_relative_noise"] == pytest.approx(result.reference_relative_noise)
    assert document["methods"]["noisy-ref"]["contrast_noise"] == pytest.approx(reference.contrast_noise)


@pytest.mark.parametrize(("method", "reason"), [
    (NoisyImageReference(variance_shape=(4, 4, 3)), "image_variance has shape (4, 4, 3), not its image's"),
    (NoisyImageReference(negative=True), "image_variance has negative values"),
])
def test_a_variance_that_does_not_fit_is_the_methods_fault(scene: SceneResult, method: Any, reason: str) -> None:
    with pytest.warns(SSSWarning, match="'noisy-ref' failed"):
        result = compare(scene, ["dijkstra", method], reference="dijkstra")
    assert reason in result.skipped["noisy-ref"]
