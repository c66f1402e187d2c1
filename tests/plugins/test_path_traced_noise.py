"""The reference's noise: its per-pixel variance from independent passes, the debiased rRMSE, --target-noise.

Tiny images and few samples, so that each check takes seconds; the bounds are a few standard errors of what
they measure (the sums run over about a thousand pixel-channels), and each one fails when the noise is not
taken out or is wrongly estimated (a factor of two in the variance).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from plugins.path_traced import PathTracedMethod  # noqa: E402
from plugins.path_traced.passes import PassSums, next_round, pass_sizes  # noqa: E402
from sss_core.compare import compare  # noqa: E402
from sss_core.geometry.camera import Camera  # noqa: E402
from sss_core.lighting.light import Light  # noqa: E402
from sss_core.pipeline import Pipeline  # noqa: E402
from sss_core.plugins import MethodEstimate  # noqa: E402
from sss_core.result import SceneResult  # noqa: E402
from sss_core.settings import SceneSettings  # noqa: E402

WIDTH, HEIGHT = 32, 24


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def skin_sphere() -> SceneResult:
    # skin1 keeps paths short (albedo <= 0.96), so a few samples give a usable image.
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20.0, resolution=16, material="skin1",
                                           light=Light(direction=(-1.0, -0.5, 0.3)), shadow_map_resolution=64))


def _camera() -> Camera:
    # Close enough that the sphere fills most of the 32x24 image: about 330 pixels on the object.
    return Camera(position=(0.0, -45.0, 0.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=30.0)


def _options(**extra: Any) -> dict[str, Any]:
    return {"spp": 16, "pass_spp": 2, "width": WIDTH, "height": HEIGHT, "max_depth": 256, **extra}


class SecondRender:
    """The path tracer again under another name, with another seed: an independent render of the same image."""

    name = "second-render"
    label = "Path-traced again, seed 1"

    def __init__(self, **options: Any) -> None:
        self.options = options

    def estimate(self, scene: SceneResult, *, camera: Camera | None = None, options: Any = None,
                 progress: Any = None) -> MethodEstimate:
        return PathTracedMethod().estimate(scene, camera=camera, options=self.options, progress=progress)


def test_two_halves_give_the_variance_of_their_mean_and_passes_of_any_size_too():
    assert pass_sizes(4, 4) == [2, 2] and pass_sizes(9, 4) == [4, 4, 1] and pass_sizes(1, 4) == [1]
    a, b = np.array([1.0, 4.0, 2.0]), np.array([3.0, 0.0, 2.0])
    sums = PassSums(3)
    for values in (a, b):
        sums.add(0, values, 2)
        sums.count(2)
    assert sums.mean()[:, 0] == pytest.approx((a + b) / 2)
    assert sums.variance_of_mean()[:, 0] == pytest.approx((a - b) ** 2 / 4)  # var(mean) of two equal halves
    # Passes of 3 and 1 samples: Σ n_k (x_k − m)² / ((P − 1) N), m weighted by the samples.
    unequal = PassSums(1)
    for n, x in ((3, 2.0), (1, 6.0)):
        unequal.add(0, np.array([x]), n)
        unequal.count(n)
    assert unequal.mean()[0, 0] == pytest.approx(3.0)
    assert unequal.variance_of_mean()[0, 0] == pytest.approx((3 * 1.0 + 1 * 9.0) / (1 * 4))
    # One pass measures nothing: its variance is unknown, never reported as zero noise.
    single = PassSums(1)
    single.add(0, np.array([5.0]), 4)
    single.count(4)
    assert single.variance_of_mean()[0, 0] == 0.0


def test_the_next_round_aims_at_the_target_from_the_inverse_square_root_law():
    # noise 0.2 at 100 samples: (0.2 / 0.05)² × 100 = 1600, and 10 % more for the estimate's own error.
    assert 1760 <= 100 + sum(next_round(100, 0.2, target=0.05, max_spp=16384, pass_spp=50)) <= 1761  # ceil's rounding
    assert next_round(100, 0.2, target=0.05, max_spp=400, pass_spp=500) == [300]
    assert next_round(100, 0.05, target=0.05, max_spp=16384, pass_spp=50) == []
    assert next_round(100, None, target=0.05, max_spp=16384, pass_spp=50) == []


def test_a_second_independent_render_is_a_perfect_method_once_the_noise_is_taken_out(skin_sphere):
    result = compare(skin_sphere, ["path-traced", SecondRender(**_options(seed=1, cache=False))],
                     reference="path-traced", camera=_camera(), options={"path-traced": _options(cache=False)})
    reference, second = result.results["path-traced"], result.results["second-render"]
    assert result.space == "image" and result.skipped == {}
    noise = result.reference_relative_noise
    assert noise is not None and noise == pytest.approx(reference.estimate.info["relative_noise"])
    assert 0.1 < noise < 0.4  # 16 spp are noisy: the raw figure below is mostly noise
    own_noise = second.estimate.info["relative_noise"]
    metrics = second.metrics
    assert metrics is not None
    # Raw: both renders' noise, sqrt(n_r² + n_e²); a variance estimated twice too large or small fails this.
    assert metrics["relative_rmse"] == pytest.approx(np.hypot(noise, own_noise), rel=0.15)
    # Debiased: both noises out, what is left is the (zero) difference of their expectations.
    assert metrics["relative_rmse_debiased"] < 0.4 * metrics["relative_rmse"]
    # With only the reference's noise out, a noisy method keeps its own: the debiasing removes what it says.
    from sss_core.analysis.metrics import comparison_metrics
    from sss_core.geometry.raster import render_linear_image

    _, mask = render_linear_image(skin_sphere.mesh, np.zeros(len(skin_sphere.mesh.vertices)), _camera(), WIDTH, HEIGHT)
    assert reference.estimate.image is not None and reference.estimate.image_variance is not None
    assert second.estimate.image is not None
    reference_only = comparison_metrics(second.estimate.image[mask], reference.estimate.image[mask],
                                        reference_variance=reference.estimate.image_variance[mask])
    assert reference_only["relative_rmse_debiased"] == pytest.approx(own_noise, rel=0.25)
    document = result.to_dict()
    assert document["reference_relative_noise"] == pytest.approx(noise)
    assert document["methods"]["second-render"]["metrics"]["relative_rmse_debiased"] == pytest.approx(
        metrics["relative_rmse_debiased"])


def test_target_noise_renders_until_it_is_reached_and_an_independent_render_agrees(skin_sphere):
    target = 0.15
    estimate = PathTracedMethod().estimate(skin_sphere, camera=_camera(),
                                           options=_options(spp=4, pass_spp=4, target_noise=target, cache=False))
    info = estimate.info
    assert info["target_noise_reached"] is True and info["relative_noise"] <= target
    assert info["pilot_spp"] == 4 and info["spp"] > 4 * 2  # a 4-spp pilot is about 0.4: it needed several times more
    assert info["spp"] <= 4 * (0.6 / target) ** 2  # and not wildly more than (pilot noise / target)² × pilot
    # Not only the renderer's own word: another render at those samples differs from it by about sqrt(2) × target.
    again = compare(skin_sphere, ["path-traced", SecondRender(**_options(spp=info["spp"], pass_spp=4, seed=7,
                                                                         cache=False))],
                    reference="path-traced", camera=_camera(),
                    options={"path-traced": _options(spp=4, pass_spp=4, target_noise=target, cache=False)})
    metrics = again.results["second-render"].metrics
    assert metrics is not None and metrics["relative_rmse"] < np.sqrt(2.0) * target * 1.2


def test_a_target_beyond_max_spp_stops_there_and_says_so(skin_sphere):
    info = PathTracedMethod().estimate(
        skin_sphere, camera=_camera(), options=_options(spp=4, pass_spp=2, target_noise=0.01, max_spp=8, cache=False)
    ).info
    assert info["spp"] == 8 and info["target_noise_reached"] is False and info["relative_noise"] > 0.01


def test_a_render_keeps_its_two_halves_and_an_entry_cached_without_them_is_rendered_again(skin_sphere, tmp_path):
    from plugins.path_traced.method import CACHE_KIND, OUTDATED_REASON
    from sss_core import cache
    from sss_core.compare import write_comparison_json

    options = _options(spp=8, pass_spp=2)  # four passes: the first and third are half A, the second and fourth B
    first = PathTracedMethod().estimate(skin_sphere, camera=_camera(), options=options)
    halves, image = first.image_halves, first.image
    assert halves is not None and image is not None and halves.shape == (2, HEIGHT, WIDTH, 3)
    assert first.info["half_spp"] == [4, 4] and first.info["cache"] == "miss"
    assert np.allclose((halves[0] + halves[1]) / 2.0, image)
    assert not np.allclose(halves[0], halves[1])  # independent passes: different noise
    # The variance of the mean of two halves is at least what their own spread says, on average over the pixels
    # ((a − b)² / 4 is one estimate of it, the spread of four passes another).
    assert first.image_variance is not None
    assert np.mean((halves[0] - halves[1]) ** 2 / 4.0) == pytest.approx(np.mean(first.image_variance), rel=0.3)
    # An entry from before the halves were kept (the same key): rendered again, and said so; the same seeds
    # give the same image.
    path = Path(first.info["cache_file"])
    with np.load(path) as stored:
        old = {name: stored[name] for name in stored.files if name != "halves"}
    np.savez_compressed(path, **old)
    again = PathTracedMethod().estimate(skin_sphere, camera=_camera(), options=options)
    assert again.info["cache"] == "outdated" and again.info["cache_outdated"] == OUTDATED_REASON
    assert again.image_halves is not None and np.allclose(again.image_halves, halves)
    hit = PathTracedMethod().estimate(skin_sphere, camera=_camera(), options=options)
    assert hit.info["cache"] == "hit" and hit.image_halves is not None and np.allclose(hit.image_halves, halves)
    assert cache.read_npz(CACHE_KIND, path.stem, required={"halves": 4}).status == "hit"
    # The comparison's JSON has the reference's noise-aware contrast beside its plain one.
    result = compare(skin_sphere, ["path-traced", "dijkstra"], reference="path-traced", camera=_camera(),
                     options={"path-traced": options})
    document = json.loads(write_comparison_json(result, tmp_path / "report.json").read_text())
    reference = document["methods"]["path-traced"]
    assert isinstance(reference["contrast_stops_noise_aware"], float) and reference["contrast_stops"] > 0
    assert document["reference_contrast_stops_noise_aware"] == reference["contrast_stops_noise_aware"]
    assert len(reference["contrast_noise_halves"]) == 2
    assert document["methods"]["dijkstra"]["contrast_stops_noise_aware"] is None
