"""The accuracy report end to end: `sss compare` with every built-in method on a tiny scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sss_core.commands.cli import main

#: Per method on this scene: the largest relative RMSE and the range of the best scale a correct build gives.
#: Measured with this test's command and the path tracer's seed 0 to 3 (``--method-option path-traced.seed=N``,
#: 8 spp, 23 December 2026): rRMSE dipole 0.285-0.323, tet-diffusion 0.321-0.352, dijkstra 0.437-0.461; best
#: scale 1.16-1.24, 0.275-0.294 (about 1/pi: the diffusion gives exitance), 0.123-0.132 (the paper's model is
#: about 8x too bright); correlation of log luminance 0.846-0.880. The bounds leave about four times that spread.
ACCURACY: dict[str, tuple[float, tuple[float, float]]] = {
    "dipole": (0.45, (0.85, 1.6)),
    "tet-diffusion": (0.5, (0.2, 0.4)),
    "dijkstra": (0.6, (0.09, 0.18)),
}
WORST_CORRELATION = 0.78


@pytest.mark.slow
def test_compare_all_methods_against_the_path_traced_reference(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path / "cache"))
    out, report = tmp_path / "panel.png", tmp_path / "report.json"
    code = main(["compare", "--method", "path-traced,dipole,tet-diffusion,dijkstra", "--model", "sphere",
                 "--size-mm", "20", "--material", "skin1", "--resolution", "16", "--shadow-map", "96",
                 "--light-dir", "-1,-0.5,0.3", "--width", "40", "--height", "30", "--spp", "8",
                 "--out", str(out), "--json", str(report)])
    assert code == 0, capsys.readouterr().err
    data = json.loads(report.read_text())
    text = json.dumps(data)
    assert out.stat().st_size > 1000
    assert data["reference"] == "path-traced" and data["space"] == "image"
    for method, (worst_rmse, scales) in ACCURACY.items():
        metrics = data["methods"][method]["metrics"]
        assert metrics["relative_rmse"] < worst_rmse, (method, metrics)
        assert metrics["correlation_log_luminance"] > WORST_CORRELATION, (method, metrics)
        assert scales[0] < metrics["scale"] < scales[1], (method, metrics)
        assert data["methods"][method]["wall_ms"] > 0
    # The physical model is closer to the truth than the single brightest path, by far more than the noise moves them.
    rmse = {method: data["methods"][method]["metrics"]["relative_rmse"] for method in ACCURACY}
    assert rmse["dipole"] < rmse["dijkstra"] - 0.05, rmse
    assert "path-traced" in text and data["methods"]["path-traced"]["metrics"] is None
