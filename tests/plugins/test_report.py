"""The accuracy report end to end: `sss compare` with every built-in method on a tiny scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sss_core.commands.cli import main

#: Per method on this scene: the largest relative RMSE and the range of the best scale a correct build gives.
#: Measured with this test's command and the path tracer's seed 0 to 2 (``--method-option path-traced.seed=N``,
#: 8 spp, 24 December 2026, every method in the path tracer's unit with single scattering): rRMSE dipole
#: 0.281-0.319, tet-diffusion 0.303-0.335, dijkstra 0.437-0.461; best scale 0.80-0.85, 0.65-0.69 (a 16-voxel
#: sphere lit from the front: P1's exit law is too bright on a face lit directly), 0.123-0.132 (the paper's model
#: is about 8x too bright); correlation of log luminance 0.846-0.895. The bounds leave about four times that spread.
ACCURACY: dict[str, tuple[float, tuple[float, float]]] = {
    "dipole": (0.45, (0.65, 1.0)),
    "tet-diffusion": (0.5, (0.5, 0.85)),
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
