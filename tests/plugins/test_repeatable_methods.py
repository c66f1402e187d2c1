"""The same ``sss compare`` gives the same numbers, for every method (issue 20).

Three real processes run one comparison of every built-in method at once on a
tiny torus: one with its own empty cache, two sharing another empty cache (as
three runs started together once gave three different tet-diffusion rRMSE
values). Their metrics must agree bit for bit: the voxel methods and the
dipole are deterministic, the path tracer is seeded, and the tetrahedral
mesh is repeatable and, where processes share a cache, one stored entry.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("pytetwild")
pytest.importorskip("mitsuba")

ROOT = Path(__file__).resolve().parents[2]
METHODS = ("dijkstra", "dijkstra-spreading", "voxel-diffusion", "dipole", "tet-diffusion", "path-traced")
COMMAND = [sys.executable, "-m", "sss_core.commands.cli", "compare", "--model", "torus", "--size-mm", "10", "--resolution", "8",
           "--shadow-map", "32", "--width", "24", "--height", "18", "--spp", "4", "--method", ",".join(METHODS),
           "--reference", "path-traced", "--method-option", "tet-diffusion.target_faces=300",
           "--method-option", "tet-diffusion.edge_length_fac=0.3"]


def _numbers(report: dict[str, Any]) -> dict[str, Any]:
    """What a person reads off a comparison: every method's metrics, the reference's contrast, the mesh's size."""
    methods = report["methods"]
    tets = methods["tet-diffusion"]["info"]
    return {"metrics": {name: methods[name].get("metrics") for name in METHODS},
            "reference_contrast_stops": report["reference_contrast_stops"],
            "tets": (tets["tets"], tets["tet_vertices"], tets["repeatable"])}


@pytest.mark.slow
def test_three_comparisons_started_together_give_identical_metrics(tmp_path: Path) -> None:
    caches = [tmp_path / "own-cache", tmp_path / "shared-cache", tmp_path / "shared-cache"]
    runs = []
    for index, cache in enumerate(caches):
        environment = {**os.environ, "SSS_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
        runs.append(subprocess.Popen([*COMMAND, "--json", str(tmp_path / f"report-{index}.json")], cwd=tmp_path,
                                     env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    try:
        errors = [run.communicate(timeout=600)[1] for run in runs]
    finally:
        for run in runs:
            if run.poll() is None:
                run.kill()
                run.wait()
    assert [run.returncode for run in runs] == [0, 0, 0], errors
    numbers = [_numbers(json.loads((tmp_path / f"report-{index}.json").read_text())) for index in range(3)]
    assert all(numbers[0]["metrics"][name] for name in METHODS if name != "path-traced")  # every method was measured
    assert numbers[0]["tets"][2] is True
    assert numbers[1] == numbers[0] and numbers[2] == numbers[0]
