from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.models import load_sphere
from sss_core.lighting.light import Light
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings

BASE = SceneSettings(model="sphere", size_mm=20.0, resolution=20, shadow_map_resolution=96)


@pytest.fixture()
def pipeline():
    p = Pipeline()
    p.update(BASE)
    return p


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"light": Light(direction=(0.0, 1.0, 0.0))}, ("shadow", "seeds", "solve", "shade")),
        ({"light": Light(intensity=2.0)}, ("shade",)),
        ({"material": "skin1"}, ("material", "kappa", "medium", "solve", "shade")),
        ({"coefficient_mode": "extinction"}, ("kappa", "medium", "solve", "shade")),
        ({"neighbourhood": 6}, ("medium", "solve", "shade")),
        ({"resolution": 24}, ("grid", "material", "kappa", "medium", "seeds", "solve", "shade")),
        ({"size_mm": 30.0}, ("mesh", "grid", "material", "kappa", "medium", "shadow", "seeds", "solve", "shade")),
        ({}, ()),
    ],
)
def test_only_the_stages_that_depend_on_a_change_rerun(pipeline, change, expected):
    result = pipeline.update(replace(BASE, **change))
    assert result.recomputed == expected
    assert set(result.timings_ms) == set(expected) | {"total"}


def test_intensity_scales_radiance_without_a_new_solve(pipeline):
    first = pipeline.update(BASE)
    brighter = pipeline.update(replace(BASE, light=Light(intensity=3.0, colour=(1.0, 0.5, 0.25))))
    np.testing.assert_allclose(brighter.vertex_radiance, first.vertex_radiance * [3.0, 1.5, 0.75])
    np.testing.assert_allclose(brighter.seeds.irradiance, first.seeds.irradiance * [3.0, 1.5, 0.75])
    assert brighter.paths is first.paths


def test_radiance_is_exactly_the_best_seed_contribution(pipeline):
    result = pipeline.update(BASE)
    depth = result.paths.optical_depth
    np.testing.assert_allclose(result.radiance, np.exp(-depth))
    # Seeds keep at least their own irradiance.
    flat = result.radiance.reshape(-1, 3)[result.seeds.voxel_index]
    assert np.all(flat >= result.seeds.irradiance * (1 - 1e-12))


def test_settings_round_trip_through_dicts():
    settings = replace(BASE, light=Light(kind="point", position=(0.0, 0.0, 80.0), colour=(1.0, 0.9, 0.8)))
    assert SceneSettings.from_dict(settings.to_dict()) == settings
    with pytest.raises(SSSInputError, match="Unknown scene settings"):
        SceneSettings.from_dict({"resolutoin": 3})
    wide = replace(BASE, neighbourhood=98)
    assert SceneSettings.from_dict(wide.to_dict()) == wide


@pytest.mark.parametrize("neighbourhood", [27, 0, "98", 98.0, True, None])
def test_a_neighbourhood_that_is_no_stencil_is_refused_when_the_settings_are_made(neighbourhood):
    with pytest.raises(SSSInputError, match=r"The setting neighbourhood must be one of 6, 18, 26, 98, 290; got "):
        SceneSettings(neighbourhood=neighbourhood)


def test_an_in_memory_mesh_can_replace_the_model():
    pipeline = Pipeline()
    pipeline.set_mesh("deformed", load_sphere(radius=1.0, subdivisions=3))
    result = pipeline.update(replace(BASE, model="deformed"))
    assert result.mesh.name == "sphere"
    stats = result.statistics()
    assert stats["occupied_voxels"] == result.grid.n_occupied and stats["seeds"] == len(result.seeds)


def test_a_pipeline_run_on_a_worker_thread_exits_cleanly():
    # The GUI runs the pipeline on a worker thread; pymeshlab loaded there used to abort the process at exit.
    import subprocess
    import sys

    code = (
        "import threading\n"
        "from sss_core.pipeline import run_scene, SceneSettings\n"
        "t = threading.Thread(target=lambda: run_scene(SceneSettings(model='bunny', resolution=16, "
        "shadow_map_resolution=64)))\n"
        "t.start(); t.join(); print('done')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "done"


def test_a_cancelled_update_keeps_its_finished_stages():
    from sss_core.errors import Cancelled

    pipeline = Pipeline()
    asked: list[str] = []

    def stop_at_material(stage: str) -> bool:
        asked.append(stage)
        return stage == "material"

    with pytest.raises(Cancelled, match="before the material stage"):
        pipeline.update(BASE, should_stop=stop_at_material)
    assert asked == ["mesh", "grid", "material"]
    resumed = pipeline.update(BASE)
    assert resumed.recomputed[0] == "material" and "grid" not in resumed.recomputed
    assert pipeline.update(BASE, should_stop=lambda stage: True).recomputed == ()  # nothing to run, nothing to stop
