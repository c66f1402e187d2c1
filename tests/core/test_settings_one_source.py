"""One source for the scene's settings: the CLI, a session and the default scene read the settings' declarations."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from app.state.session import validate_settings
from sss_core.commands.cli import build_parser, settings_from_args
from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light
from sss_core.options import declared
from sss_core.scenes.defaults import default_light, default_scene
from sss_core.settings import SceneSettings

#: Fields with no flag on the command line, on purpose.
NOT_ON_THE_COMMAND_LINE = {"light", "shadow_map_pixels_per_voxel"}


def _actions() -> dict[str, argparse.Action]:
    render = build_parser()._subparsers._group_actions[0].choices["render"]  # type: ignore[union-attr]
    return {flag: action for action in render._actions for flag in action.option_strings}


def _declarations() -> list[tuple[type, str]]:
    return [(SceneSettings, f.name) for f in dataclasses.fields(SceneSettings) if f.name not in NOT_ON_THE_COMMAND_LINE] \
        + [(Light, f.name) for f in dataclasses.fields(Light)]


def test_the_command_line_with_no_options_is_the_default_scene():
    args = build_parser().parse_args(["render"])
    assert settings_from_args(args) == SceneSettings() == default_scene() == validate_settings({})


def test_one_default_scene_and_one_default_light():
    assert SceneSettings().light == Light() == default_light()
    assert default_scene(64) == SceneSettings(resolution=64)


@pytest.mark.parametrize(("schema", "name"), _declarations(), ids=lambda x: getattr(x, "__name__", x))
def test_every_flag_takes_its_default_choices_and_help_from_the_declaration(schema, name):
    field = declared(schema, name)
    assert field.flag is not None and field.help
    action = _actions()[field.flag]
    default = str(field.default) if name == "material" else field.default
    assert action.default == default
    assert action.help == field.help.replace("%", "%%")
    assert (tuple(action.choices) if action.choices is not None else None) == field.choices


@pytest.mark.parametrize(("flag", "value", "field"), [
    ("--resolution", "4", "resolution"), ("--resolution", "600", "resolution"),
    ("--size-mm", "0", "size_mm"), ("--shadow-map", "2", "shadow_map_resolution"),
    ("--intensity", "0", "intensity"),
])
def test_the_command_line_and_a_session_refuse_the_same_out_of_range_values(flag, value, field, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["render", flag, value])
    assert flag in capsys.readouterr().err
    number = float(value) if "." in value or field in ("size_mm", "intensity") else int(value)
    data = {"light": {field: number}} if field == "intensity" else {field: number}
    with pytest.raises(SSSInputError, match=field):
        validate_settings(data)


@pytest.mark.parametrize(("flag", "value"), [("--resolution", "8"), ("--resolution", "512"), ("--shadow-map", "4"),
                                              ("--size-mm", "0.001")])
def test_the_ends_of_a_declared_range_are_accepted_by_both(flag, value):
    args = build_parser().parse_args(["render", flag, value])
    settings = settings_from_args(args)
    assert SceneSettings.from_dict(settings.to_dict()) == settings


def test_a_session_round_trips_every_setting():
    settings = SceneSettings(model="torus", resolution=40, material="veined:marble+ketchup",
                             coefficient_mode="extinction", neighbourhood=18, radiance_model="spreading",
                             shadow_map_resolution=64, voxelize_method="parity",
                             light=Light(kind="point", position=(10.0, -100.0, 20.0), intensity=2.0,
                                         colour=(1.0, 0.5, 0.25)))
    assert validate_settings(settings.to_dict()) == settings


@pytest.mark.parametrize(("data", "words"), [
    ({"neighbourhood": 7}, "The setting neighbourhood must be one of 6, 18, 26, 98, 290"),
    ({"backend": "tpu"}, "The setting backend must be one of cpu, gpu, auto"),
    ({"radiance_model": 3}, "The setting radiance_model must be one of"),
    ({"light": {"direction": [0, 0, 0]}}, "The light's direction must be non-zero"),
    ({"light": {"colour": [1, -1, 0]}}, "The light's colour's components must be a finite number from 0"),
    ({"light": {"kind": "spot"}}, "The light's kind must be one of directional, point"),
    ({"resolution": 64.5}, "The setting resolution must be a whole number from 8 to 512"),
])
def test_a_value_that_does_not_fit_is_named_in_one_sentence(data, words):
    with pytest.raises(SSSInputError) as raised:
        SceneSettings.from_dict(data)
    assert str(raised.value).startswith(words), str(raised.value)
    assert str(raised.value).count(". ") == 0 and str(raised.value).endswith(".")
