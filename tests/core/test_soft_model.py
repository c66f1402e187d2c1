"""The ``soft`` radiance model through the pipeline, the commands, the comparison method and sessions."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from sss_core.commands.cli import EXIT_BAD_INPUT, main
from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.plugins import get_method
from sss_core.settings import SceneSettings
from sss_core.shading.spreading import lit_face_level
from sss_core.solver.soft_voxels import nearest_occupied_voxel

from ..refusals import assert_one_sentence_refusal

BUNNY = SceneSettings(model="bunny", resolution=12, shadow_map_resolution=48)


@pytest.fixture(scope="module")
def pipeline_and_paper():
    pipeline = Pipeline()
    return pipeline, pipeline.update(BUNNY)


def test_soft_at_zero_is_the_paper_model_on_the_bunny(pipeline_and_paper) -> None:
    pipeline, paper = pipeline_and_paper
    cold = pipeline.update(replace(BUNNY, radiance_model="soft", temperature=0.0))
    assert cold.recomputed == ("shade",)
    np.testing.assert_array_equal(cold.vertex_radiance, paper.vertex_radiance)
    np.testing.assert_array_equal(cold.optical_depth, paper.paths.optical_depth)
    tiny = pipeline.update(replace(BUNNY, radiance_model="soft", temperature=1e-12))
    reached = np.isfinite(paper.paths.optical_depth)
    np.testing.assert_allclose(tiny.optical_depth[reached], paper.paths.optical_depth[reached], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tiny.vertex_radiance, paper.vertex_radiance, rtol=1e-8)


def test_a_light_colour_change_shades_without_solving_again(pipeline_and_paper) -> None:
    pipeline, _ = pipeline_and_paper
    warm = pipeline.update(replace(BUNNY, radiance_model="soft", temperature=0.5))
    brighter = pipeline.update(replace(warm.settings, light=replace(warm.settings.light, colour=(1.0, 0.5, 0.25))))
    assert brighter.recomputed == ("shade",)
    assert brighter.radiance_depth is warm.radiance_depth  # the same D_T, kept
    np.testing.assert_allclose(brighter.vertex_radiance, warm.vertex_radiance * [1.0, 0.5, 0.25])
    assert brighter.statistics()["temperature"] == 0.5


def test_at_one_the_walk_is_darker_deep_inside_and_brighter_at_the_seeds(pipeline_and_paper) -> None:
    pipeline, paper = pipeline_and_paper
    warm = pipeline.update(replace(BUNNY, radiance_model="soft", temperature=1.0))
    depth = paper.paths.optical_depth
    deep = np.isfinite(depth) & (depth > 3.0)
    assert deep.any()
    # A walk that steps at random spreads out (diffusion): it reaches deep voxels with far less light than the
    # one straight best path (docs/model.md: its decay per voxel is about sqrt(6 h κ), above h κ for h κ < 6)...
    assert np.median(warm.optical_depth[deep] - depth[deep]) > 1.0
    # ...while at a seed the walks that come back add to the seed's own light.
    seeds = paper.seeds.voxel_index
    own = np.isclose(depth.reshape(-1, 3)[seeds], paper.seeds.initial_depth[:, None])
    assert np.all(warm.optical_depth.reshape(-1, 3)[seeds][own] <= depth.reshape(-1, 3)[seeds][own] + 1e-12)


def test_the_comparison_method_at_zero_is_dijkstra_and_its_level_scales(pipeline_and_paper) -> None:
    _, paper = pipeline_and_paper
    method = get_method("dijkstra-soft")
    cold = method.estimate(paper, options={"temperature": 0.0})
    np.testing.assert_array_equal(cold.vertex_radiance, paper.vertex_radiance)
    lower = method.estimate(paper, options={"temperature": 0.0, "level": "spreading"})
    values = paper.material.values
    assert values is not None
    level = lit_face_level(values[0], values[1], eta=1.5)  # marble's η
    np.testing.assert_allclose(lower.vertex_radiance, paper.vertex_radiance * level, rtol=1e-12)
    assert lower.info["temperature"] == 0.0 and lower.info["level"] == "spreading"
    with pytest.raises(SSSInputError, match="temperature"):
        method.estimate(paper, options={"temperature": -1.0})


def test_render_writes_d_t_and_the_picked_voxels_path_density(tmp_path, capsys) -> None:
    import pyvista as pv

    fields = tmp_path / "soft.vti"
    code = main(["render", "--model", "sphere", "--resolution", "10", "--shadow-map", "48", "--radiance-model", "soft",
                 "--temperature", "0.5", "--pick", "0,0,0", "--fields", str(fields)])
    capsys.readouterr()
    assert code == 0
    image = pv.read(fields)
    assert image.field_data["temperature"][0] == 0.5
    assert str(image.field_data["radiance_model"][0]) == "soft"
    density = np.asarray(image.point_data["path_density"])
    depth = np.asarray(image.point_data["optical_depth"])
    assert density.shape == depth.shape == (image.n_points, 3)
    centre = int(np.argmin(np.linalg.norm(image.points, axis=1)))
    assert np.all(density[centre] >= 1.0)  # the picked voxel: its paths end there
    assert np.all(density[np.isnan(depth[:, 0])] == 0)  # no path crosses an empty voxel


def test_render_refuses_a_bad_temperature_and_a_pick_without_fields(capsys) -> None:
    assert main(["render", "--temperature", "-1"]) == EXIT_BAD_INPUT
    assert_one_sentence_refusal(capsys.readouterr().err, names="--temperature", value="-1")
    assert main(["render", "--temperature", "warm"]) == EXIT_BAD_INPUT
    assert_one_sentence_refusal(capsys.readouterr().err, names="--temperature", value="warm")
    assert main(["render", "--pick", "1,2,3"]) == EXIT_BAD_INPUT
    assert_one_sentence_refusal(capsys.readouterr().err, names=("--pick", "--fields"))


def test_teach_shows_the_soft_values_and_edge_uses(capsys) -> None:
    assert main(["teach", "--graph", "paper", "--temperature", "1", "--json"]) == 0
    lesson = json.loads(capsys.readouterr().out)
    soft = lesson["soft"]
    assert soft["target"] == "E" and soft["temperature"] == 1.0
    assert round(soft["values"]["E"], 4) == 8.3378
    uses = {(a, b): there + back for a, b, there, back in soft["edge_use"]}
    assert uses[("C", "E")] > uses[("A", "E")] > 0  # at T = 1 the shortcuts carry light too
    assert main(["teach", "--graph", "paper", "--json"]) == 0
    assert "soft" not in json.loads(capsys.readouterr().out)  # only when a temperature is given


def test_sessions_keep_the_temperature_and_refuse_a_bad_one() -> None:
    from app.state.session import validate_settings

    settings = replace(BUNNY, radiance_model="soft", temperature=0.25)
    assert SceneSettings.from_dict(settings.to_dict()) == settings
    assert validate_settings(settings.to_dict()).temperature == 0.25
    with pytest.raises(SSSInputError) as caught:
        validate_settings({**settings.to_dict(), "temperature": "warm"})
    assert_one_sentence_refusal(str(caught.value), names="temperature", value="'warm'")


def test_picking_takes_the_nearest_occupied_voxel(pipeline_and_paper) -> None:
    _, paper = pipeline_and_paper
    grid = paper.grid
    voxel = nearest_occupied_voxel(grid, (1e3, 0.0, 0.0))  # far outside: the occupied voxel with the largest x
    occupied = np.argwhere(grid.occupancy)
    assert np.unravel_index(voxel, grid.shape)[0] == occupied[:, 0].max()
