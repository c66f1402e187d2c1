"""The accuracy report end to end: `sss compare` with every built-in method on a tiny scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sss_core.cli import main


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
    for method in ("dipole", "tet-diffusion", "dijkstra"):
        metrics = data["methods"][method]["metrics"]
        assert 0.0 <= metrics["relative_rmse"] < 2.0
        assert -1.0 <= metrics["correlation_log_luminance"] <= 1.0
        assert metrics["scale"] > 0
        assert data["methods"][method]["wall_ms"] > 0
    assert "path-traced" in text and data["methods"]["path-traced"]["metrics"] is None
