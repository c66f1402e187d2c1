"""A damaged tetrahedral-mesh cache entry is rebuilt by ``sss compare``, never fatal (it used to fail every run)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sss_core import cache
from sss_core.commands.cli import main

pytest.importorskip("pytetwild")

ARGS = ["compare", "--model", "sphere", "--size-mm", "10", "--resolution", "8", "--shadow-map", "32",
        "--method", "tet-diffusion", "--method-option", "tet-diffusion.target_faces=300",
        "--method-option", "tet-diffusion.edge_length_fac=0.3", "--method-option", "tet-diffusion.volume=false"]


def _compare(tmp_path: Path) -> dict:  # type: ignore[type-arg]
    report = tmp_path / "report.json"
    assert main([*ARGS, "--json", str(report)]) == 0
    return json.loads(report.read_text())["methods"]["tet-diffusion"]["info"]  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:  # type: ignore[type-arg]
    """One cache folder with one tetrahedral mesh built by ``sss compare``."""
    folder = tmp_path_factory.mktemp("tet-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(cache.ENV_VAR, str(folder / "cache"))
        return folder, _compare(folder)


@pytest.mark.parametrize("damage", ["empty", "truncated", "text"])
def test_a_damaged_tet_mesh_entry_is_removed_and_rebuilt(damage: str, built: tuple[Path, dict],  # type: ignore[type-arg]
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    folder, first = built
    monkeypatch.setenv(cache.ENV_VAR, str(folder / "cache"))
    entry = Path(first["cache_path"])
    assert first["cache"] == "miss" and entry.parent == folder / "cache" / "tets"
    good = entry.read_bytes()
    entry.write_bytes({"empty": b"", "truncated": good[: len(good) // 3], "text": b"tets go here\n"}[damage])
    again = _compare(folder)
    assert again["cache"] == "damaged" and again["cache_damaged"] and again["tets"] > 0
    assert _compare(folder)["cache"] == "hit"  # and stored whole in its place
