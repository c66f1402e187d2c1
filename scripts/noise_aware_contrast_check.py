"""The noise-aware contrast against a known truth: synthetic images, two gamma-noised halves, every case printed.

Each case is a truth of 4000 samples (luminance spread evenly in log over 7.8 stops, a dark plateau under
a 7.5-stop ramp, log-normal, a compact log-normal of 3.3 stops, an exponential fall from the top, half
the samples dark under an 8-stop ramp) and two independent halves with gamma noise of relative size
``rel`` per half, either falling with brightness as a path tracer's (rel at the 5th percentile,
rel sqrt(L5 / L) elsewhere) or the same everywhere. It prints the plain contrast's error (of the halves'
mean) and the noise-aware one's, the noise-aware one on the noiseless truth, the halves' noise at the
percentiles and whether the noise-aware figure is trusted (:data:`NOISE_AWARE_NOISE_LIMITS`), then the
largest error of a trusted one::

    python scripts/noise_aware_contrast_check.py

A developer check of the limits' claim (docs/compare.md), seeded, a few seconds; not a test.
"""

from __future__ import annotations

import numpy as np

from sss_core.analysis.metrics import (
    NOISE_AWARE_NOISE_LIMITS,
    contrast_stops,
    noise_aware_contrast_noise,
    noise_aware_contrast_stops,
)

COUNT = 4000


def truth_of(kind: str, rng: np.random.Generator) -> np.ndarray:
    """One synthetic truth of :data:`COUNT` samples."""
    if kind == "log-uniform":
        return np.asarray(2.0 ** rng.uniform(0.0, 7.0 / 0.9, COUNT))
    if kind == "plateau":
        return np.concatenate([np.ones(COUNT // 2), 2.0 ** rng.uniform(0.0, 7.5, COUNT - COUNT // 2)])
    if kind == "log-normal":
        return np.asarray(2.0 ** (rng.standard_normal(COUNT) * 7.0 / 3.29))
    if kind == "compact":
        return np.asarray(2.0 ** (rng.standard_normal(COUNT) * 3.3 / 3.29))
    if kind == "steep":
        return np.asarray(2.0 ** -rng.exponential(1.5, COUNT))
    return np.concatenate([np.ones(COUNT // 2), np.geomspace(1.0, 256.0, COUNT - COUNT // 2)])  # dark+ramp


def main() -> None:
    rng = np.random.default_rng(2)
    worst = 0.0
    print(f"{'truth':<12}{'noise':<10}{'rel':>5}{'stops':>7}{'plain':>7}{'aware':>7}{'noiseless':>10}"
          f"{'halves noise':>14}  trusted")
    for kind in ("log-uniform", "plateau", "log-normal", "compact", "steep", "dark+ramp"):
        for rel in (0.25, 0.5, 0.7, 1.0):
            for noise in ("falling", "constant"):
                truth = truth_of(kind, rng)
                relative = (rel * np.sqrt(np.quantile(truth, 0.05) / truth) if noise == "falling"
                            else np.full(COUNT, rel))
                shape = 1.0 / relative**2
                a, b = rng.gamma(shape, truth / shape), rng.gamma(shape, truth / shape)
                halves_noise = noise_aware_contrast_noise(a, b, (relative * truth) ** 2 / 2.0)
                trusted = all(n <= limit for n, limit in zip(halves_noise, NOISE_AWARE_NOISE_LIMITS, strict=True))
                exact = contrast_stops(truth)
                error = noise_aware_contrast_stops(a, b) - exact
                if trusted:
                    worst = max(worst, abs(error))
                print(f"{kind:<12}{noise:<10}{rel:>5.2f}{exact:>7.2f}{contrast_stops((a + b) / 2) - exact:>+7.2f}"
                      f"{error:>+7.2f}{noise_aware_contrast_stops(truth, truth) - exact:>+10.3f}"
                      f"{halves_noise[0]:>9.2f},{halves_noise[1]:.2f}  {trusted}")
    print(f"largest error of a trusted noise-aware contrast: {worst:.2f} stops")


if __name__ == "__main__":
    main()
