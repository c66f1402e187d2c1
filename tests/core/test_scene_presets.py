"""Scene presets: each loads and renders, the CLI lists and renders them, bad names and mixes are one sentence;
the metrication measure on the stencil spheres."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sss_core.analysis.metrication import metrication_error
from sss_core.commands.cli import main
from sss_core.errors import SSSInputError
from sss_core.outputs.render import render_image
from sss_core.pipeline import Pipeline, run_scene
from sss_core.scenes.presets import PRESETS, describe_scene, list_presets, preset, scene_caption
from sss_core.settings import SceneSettings

from ..refusals import assert_one_sentence_refusal

TINY = 12


@pytest.fixture(scope="module")
def pipeline() -> Pipeline:
    return Pipeline()


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_loads_and_renders(name: str, pipeline: Pipeline) -> None:
    chosen = preset(name)
    result = pipeline.update(chosen.settings_at(TINY))
    assert result.settings.resolution == TINY and len(result.seeds) > 0
    image = render_image(result, camera=chosen.camera(result.mesh), width=48, height=36)
    assert image.shape == (36, 48, 3) and image.max() > 0  # the object is lit and in view
    caption = scene_caption(chosen, result)
    assert caption.startswith(chosen.caption)
    if chosen.measures_metrication:
        assert f"{chosen.settings.neighbourhood}-neighbour graph" in caption


def test_the_presets_make_their_points() -> None:
    assert {PRESETS["coefficient-transport"].settings.coefficient_mode,
            PRESETS["coefficient-extinction"].settings.coefficient_mode} == {"transport", "extinction"}
    assert [PRESETS[f"stencil-{n}"].settings.neighbourhood for n in (6, 18, 26, 98, 290)] == [6, 18, 26, 98, 290]
    assert {str(PRESETS[f"material-{m}"].settings.material) for m in ("marble", "skin", "ketchup")} == \
        {"marble", "skin1", "ketchup"}
    assert PRESETS["veined-backlit"].settings.material.kind == "veined"


def test_an_unknown_preset_is_one_sentence() -> None:
    with pytest.raises(SSSInputError, match="no scene preset 'statue'.*list-presets"):
        preset("statue")


def test_the_metrication_error_falls_with_wider_stencils() -> None:
    errors = {n: metrication_error(run_scene(preset(f"stencil-{n}").settings_at(24))) for n in (6, 26, 290)}
    assert errors[6].mean > errors[26].mean > errors[290].mean > 0
    assert errors[6].max > 0.2 > errors[26].max  # 6 neighbours: paths far too long; 26: within its 12.8 % and a margin
    assert errors[26].max < 0.15


def test_metrication_needs_a_homogeneous_material() -> None:
    result = run_scene(SceneSettings(model="sphere", resolution=12, material="veined:marble+ketchup"))
    with pytest.raises(SSSInputError, match="homogeneous material"):
        metrication_error(result)


def test_a_scene_without_preset_is_described() -> None:
    settings = SceneSettings(model="sphere", resolution=16, coefficient_mode="extinction", neighbourhood=6)
    assert describe_scene(settings) == ("sphere in marble, κ = σt' (extinction), 6 neighbours, directional light, "
                                        "16 voxels across.")
    assert scene_caption(None, None) == ""


def test_the_cli_lists_and_renders_presets(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", "--list-presets"]) == 0
    assert capsys.readouterr().out.strip() == list_presets()
    out = tmp_path / "s.png"
    assert main(["render", "--preset", "stencil-26", "--resolution", str(TINY), "--out", str(out),
                 "--width", "64", "--height", "48"]) == 0
    printed = capsys.readouterr().out
    assert out.is_file() and "preset stencil-26: Metrication" in printed and "26-neighbour graph" in printed


def test_a_preset_s_default_image_is_named_after_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["render", "--preset", "stencil-6", "--resolution", str(TINY), "--width", "32", "--height", "24"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["stencil-6.png"]


@pytest.mark.parametrize(("argv", "names", "value", "message"), [
    (["--preset", "nope"], "preset", "nope", "no scene preset 'nope'"),
    (["--preset", "thin-thick", "--material", "skin1"], ["--material", "--preset thin-thick"], None,
     "--material cannot be given with --preset thin-thick"),
    (["--preset", "thin-thick", "--azimuth", "10"], ["--azimuth", "--preset thin-thick"], None,
     "--azimuth cannot be given with --preset"),
])
def test_bad_preset_options_are_one_sentence(argv: list[str], names: str | list[str], value: str | None,
                                             message: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "never.png"
    assert main(["render", *argv, "--resolution", str(TINY), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in assert_one_sentence_refusal(err, names=names, value=value) and not out.exists()


def test_render_without_a_preset_keeps_its_default_resolution() -> None:
    from sss_core.commands.cli import build_parser, settings_from_args
    from sss_core.settings import DEFAULT_RESOLUTION as RESOLUTION

    assert settings_from_args(build_parser().parse_args(["render"])).resolution == RESOLUTION
    assert np.isclose(settings_from_args(build_parser().parse_args(["render", "--resolution", "16"])).resolution, 16)
