from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_sphere
from sss_core.geometry.voxelize import solid_voxelize
from sss_core.medium.material import PRESETS, MaterialSpec, attenuation, attenuation_field, build_material


def test_twelve_jensen_presets_with_marble_as_published():
    assert len(PRESETS) == 12
    assert PRESETS["marble"].sigma_s_prime == (2.19, 2.62, 3.00)
    assert PRESETS["marble"].sigma_a == (0.0021, 0.0041, 0.0071)


def test_transport_coefficient_is_the_diffusion_decay():
    sigma_s, sigma_a = np.array([1.0]), np.array([0.01])
    assert attenuation(sigma_s, sigma_a)[0] == pytest.approx(np.sqrt(3 * 0.01 * 1.01))
    assert attenuation(sigma_s, sigma_a, mode="extinction")[0] == pytest.approx(1.01)


@pytest.mark.parametrize("bad", [-0.1, np.nan, np.inf])
def test_negative_or_non_finite_coefficients_are_refused(bad):
    with pytest.raises(SSSInputError, match="coefficient"):
        attenuation(np.array([1.0]), np.array([bad]))


def test_unknown_coefficient_modes_are_refused():
    with pytest.raises(SSSInputError, match="coefficient mode"):
        attenuation(np.array([1.0]), np.array([0.1]), mode="bogus")  # type: ignore[arg-type]


KNOWN_LIST = "the presets are apple, chicken1, .*wholemilk"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        # An unknown preset, alone or in a mix: named, and the known ones listed.
        ("jade", f"Unknown material preset 'jade'; {KNOWN_LIST}"),
        ("veined:marble+jade", f"Unknown material preset 'jade' in 'veined:marble\\+jade'; {KNOWN_LIST}"),
        ("layered:jelly", f"Unknown material preset 'jelly' in 'layered:jelly'; {KNOWN_LIST}"),
        # Empty parts.
        ("", f"names no material; {KNOWN_LIST}"),
        ("   ", "names no material"),
        (",eta=1.3", "names no material"),
        ("layered:", f"needs two presets after 'layered:', as in layered:skin1\\+marble; {KNOWN_LIST}"),
        ("veined:marble+", "needs two presets after 'veined:'"),
        ("veined:+ketchup", "needs two presets"),
        ("layered:marble", "needs two presets"),
        ("marble,eta=", "'eta=' in 'marble,eta=' needs a value"),
        # Too many parts.
        ("layered:skin1+marble+cream", "needs two presets"),
        ("marble:skin1", "a preset stands alone"),
        ("marble,eta=1.3,eta=1.4", "'eta' is given twice"),
        # Options a material does not take, or does not know.
        ("marble,scale=3", "not one a preset material takes; write ,eta=..."),
        ("layered,seed=3", "not one a layered material takes"),
        ("veined,colour=red", "not one a veined material takes"),
        ("veined,4", "'4' in 'veined,4' is not one a veined material takes"),
        # Bad numbers.
        ("veined,scale=abc", "scale=abc in 'veined,scale=abc' must be a number"),
        ("veined,seed=1.5", "seed=1.5 .* must be a whole number"),
        ("marble,eta=1,3", "'3' in 'marble,eta=1,3' is not one"),
        # Negative, zero, NaN or infinite values.
        ("veined,scale=-1", "scale must be a positive length in mm, at most 1e6 .*; got -1.0"),
        ("veined,scale=1e300", "scale must be a positive length in mm, at most 1e6"),
        ("layered,scale=0", "scale must be a positive length"),
        ("veined,scale=nan", "scale=nan .* must be a finite number"),
        ("veined,scale=inf", "scale=inf .* must be a finite number"),
        ("veined,seed=-2", "seed must be a whole number from 0; got -2"),
        ("marble,eta=nan", "eta=nan .* must be a finite number"),
        ("marble,eta=-1", "eta must be a number from 1 to 3; got -1.0"),
        ("marble,eta=0.5", "eta must be a number from 1 to 3"),
        ("skin1,eta=4", "eta must be a number from 1 to 3"),
        # An unknown mix kind (mode).
        ("striped:marble+ketchup", "Unknown material kind 'striped' in 'striped:marble\\+ketchup'; use layered or veined"),
        (":marble+ketchup", "Unknown material kind ''"),
    ],
)
def test_malformed_material_text_is_refused_with_one_sentence(text, match):
    with pytest.raises(SSSInputError, match=match) as caught:
        MaterialSpec.parse(text)
    message = str(caught.value)
    assert "\n" not in message and message.endswith(".")


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"kind": "striped"}, "Unknown material kind 'striped'; use preset, layered, veined"),
        ({"primary": "jade"}, "Unknown material preset 'jade'"),
        ({"kind": "veined", "secondary": "jelly"}, "Unknown material preset 'jelly'"),
        ({"scale_mm": float("nan")}, "scale must be a positive length"),
        ({"scale_mm": -2.0}, "scale must be a positive length"),
        ({"scale_mm": "6"}, "scale must be a positive length"),
        ({"seed": -1}, "seed must be a whole number"),
        ({"seed": 2.5}, "seed must be a whole number"),
        ({"eta": float("inf")}, "eta must be a number from 1 to 3"),
        ({"eta": "glass"}, "eta must be a number from 1 to 3; got 'glass'"),
    ],
)
def test_a_material_spec_validates_itself_when_made(fields, match):
    with pytest.raises(SSSInputError, match=match):
        MaterialSpec(**fields)


def test_text_that_is_not_a_string_is_refused():
    with pytest.raises(SSSInputError, match="A material is text such as 'marble'"):
        MaterialSpec.parse(7)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("text", "canonical"),
    [
        ("marble", "marble"),
        (" Marble ", "marble"),
        ("skin1,eta=1.3", "skin1"),  # the preset's own eta is the default, so it is not written
        ("marble,eta=1.4", "marble,eta=1.4"),
        ("layered", "layered:skin1+marble"),
        ("veined", "veined:marble+ketchup"),
        ("veined:ketchup+marble, seed=3 ,scale=2.5", "veined:ketchup+marble,scale=2.5,seed=3"),
        ("layered:cream+apple,scale=6", "layered:cream+apple"),
        ("veined,scale=0.1", "veined:marble+ketchup,scale=0.1"),
        ("veined,eta=1.2345678901234567", "veined:marble+ketchup,eta=1.2345678901234567"),
    ],
)
def test_the_text_form_reads_back_to_the_same_spec(text, canonical):
    spec = MaterialSpec.parse(text)
    assert str(spec) == canonical
    assert MaterialSpec.parse(canonical) == spec


def test_each_preset_carries_its_index_of_refraction():
    assert PRESETS["marble"].eta == 1.5
    assert {name: p.eta for name, p in PRESETS.items() if name != "marble"} == dict.fromkeys(set(PRESETS) - {"marble"}, 1.3)
    assert MaterialSpec.parse("marble").eta == 1.5 and MaterialSpec.parse("skin1").eta == 1.3
    # A mix takes its primary preset's: the veins run through marble, the layers' skin is skin1.
    assert MaterialSpec.parse("veined").eta == 1.5 and MaterialSpec.parse("layered").eta == 1.3
    assert MaterialSpec.parse("skin1,eta=1.44").eta == 1.44


def test_mix_options_reach_the_built_material(sphere_grid):
    default = build_material(sphere_grid, MaterialSpec.parse("veined"))
    other_seed = build_material(sphere_grid, MaterialSpec.parse("veined,seed=3"))
    finer = build_material(sphere_grid, MaterialSpec.parse("veined,scale=2"))
    assert (default.sigma_a != other_seed.sigma_a).any() and (default.sigma_a != finer.sigma_a).any()
    assert other_seed.description == "veined:marble+ketchup,seed=3"


def test_scene_settings_hold_a_parsed_material_and_write_its_text():
    from sss_core.settings import SceneSettings

    settings = SceneSettings(material="veined:marble+ketchup,scale=4")
    assert settings.material == MaterialSpec("veined", "marble", "ketchup", scale_mm=4.0)
    values = settings.to_dict()
    assert values["material"] == "veined:marble+ketchup,scale=4"
    assert SceneSettings.from_dict(values) == settings
    assert SceneSettings().material == MaterialSpec.parse("marble")
    with pytest.raises(SSSInputError, match="Unknown material preset 'jelly'"):
        SceneSettings.from_dict({"material": "layered:jelly"})
    with pytest.raises(SSSInputError, match="The setting material must be text"):
        SceneSettings.from_dict({"material": ["marble"]})


@pytest.fixture(scope="module")
def sphere_grid():
    return solid_voxelize(scale_to_mm(load_sphere(), size_mm=30.0), resolution=40)


def test_presets_fill_only_occupied_voxels(sphere_grid):
    field = build_material(sphere_grid, MaterialSpec.parse("skin1"))
    assert field.homogeneous
    np.testing.assert_array_equal(field.sigma_a[sphere_grid.occupancy], np.tile(PRESETS["skin1"].sigma_a, (sphere_grid.n_occupied, 1)))
    assert not field.sigma_a[~sphere_grid.occupancy].any()


@pytest.mark.parametrize("mode", ["transport", "extinction"])
def test_a_uniform_material_gives_the_same_kappa_as_its_per_voxel_arrays(sphere_grid, mode):
    field = build_material(sphere_grid, MaterialSpec.parse("marble"))
    assert field.arrays is None  # nothing per voxel is made until someone asks
    kappa = attenuation_field(field, mode=mode)
    assert np.moveaxis(kappa, -1, 0).flags.c_contiguous  # the solver's layout, shared without a copy
    np.testing.assert_array_equal(kappa, attenuation(field.sigma_s_prime, field.sigma_a, mode=mode))
    assert not kappa[~sphere_grid.occupancy].any()


@pytest.mark.parametrize("text", ["veined:marble+ketchup", "layered:skin1+marble"])
def test_heterogeneous_materials_mix_two_presets(sphere_grid, text):
    spec = MaterialSpec.parse(text)
    field = build_material(sphere_grid, spec)
    assert not field.homogeneous
    values = field.sigma_a[sphere_grid.occupancy][:, 1]
    low, high = sorted([PRESETS[spec.primary].sigma_a[1], PRESETS[spec.secondary].sigma_a[1]])
    assert values.min() >= low - 1e-12 and values.max() <= high + 1e-12
    share_secondary = np.mean(np.isclose(values, PRESETS[spec.secondary].sigma_a[1]))
    assert 0.01 < share_secondary < 0.95
