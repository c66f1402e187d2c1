"""The Mitsuba 3 reference: options, the same rays as the raster, media, the cache and progress.

Images are tiny and sample counts low; assertions allow for the Monte Carlo noise they measure.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from plugins.path_traced import PathTracedMethod, PathTracedOptions  # noqa: E402
from plugins.path_traced.mitsuba_env import _llvm_major, find_libllvm, mitsuba  # noqa: E402
from sss_core.errors import SSSInputError  # noqa: E402
from sss_core.geometry.camera import Camera  # noqa: E402
from sss_core.geometry.raster import render_linear_image  # noqa: E402
from sss_core.lighting.light import Light  # noqa: E402
from sss_core.pipeline import Pipeline  # noqa: E402
from sss_core.settings import SceneSettings  # noqa: E402

WIDTH, HEIGHT = 32, 24


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def skin_sphere():
    # skin1 keeps paths short (albedo <= 0.96), so a few samples give a usable image.
    return Pipeline().update(
        SceneSettings(
            model="sphere",
            size_mm=20.0,
            resolution=16,
            material="skin1",
            light=Light(direction=(-1.0, -0.5, 0.3)),
            shadow_map_resolution=64,
        )
    )


def _camera(focal_point=(0.0, 0.0, 0.0)) -> Camera:
    return Camera(position=(0.0, -70.0, 0.0), focal_point=focal_point, view_up=(0.0, 0.0, 1.0), view_angle=30.0)


def _options(**extra):
    return {"spp": 4, "pass_spp": 2, "width": WIDTH, "height": HEIGHT, "max_depth": 256, **extra}


def test_options_are_validated_and_defaults_follow_the_material():
    assert PathTracedOptions.from_mapping(None, material="marble").eta == 1.5
    assert PathTracedOptions.from_mapping(None, material="skin1").eta == 1.3
    assert PathTracedOptions.from_mapping({"max_depth": 64}, material="skin1").rr_depth == 64
    with pytest.raises(SSSInputError, match="Unknown path-traced options"):
        PathTracedOptions.from_mapping({"samples": 4}, material="marble")
    with pytest.raises(SSSInputError, match="boundary"):
        PathTracedOptions.from_mapping({"boundary": "glass"}, material="marble")
    with pytest.raises(SSSInputError, match="spp"):
        PathTracedOptions.from_mapping({"spp": 0}, material="marble")


def test_llvm_lookup_prefers_new_versions_and_skips_llvm_14():
    assert _llvm_major("/usr/lib/x86_64-linux-gnu/libLLVM-19.so") == 19
    assert _llvm_major("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1") == 19
    assert _llvm_major("/usr/lib/llvm-15/lib/libLLVM.so") == 15
    found = find_libllvm()
    assert found is None or _llvm_major(found) == 0 or _llvm_major(found) >= 15
    _, variant = mitsuba()
    assert variant in ("llvm_ad_mono", "llvm_ad_rgb", "scalar_rgb")


def test_reference_uses_the_raster_s_rays_reports_progress_and_caches(skin_sphere):
    camera = _camera(focal_point=(4.0, 0.0, 3.0))  # off-centre, so a mirrored image would not match
    calls = []
    first = PathTracedMethod().estimate(
        skin_sphere, camera=camera, options=_options(), progress=lambda fraction, text: calls.append((fraction, text))
    )
    image = first.image
    assert image is not None and image.shape == (HEIGHT, WIDTH, 3)
    _, mask = render_linear_image(skin_sphere.mesh, np.zeros(len(skin_sphere.mesh.vertices)), camera, WIDTH, HEIGHT)
    assert mask.sum() > 50 and np.all(np.isfinite(image)) and np.all(image >= 0)
    if first.info["sampling"] == "pixel-centre":
        # Same rays as the raster: nothing outside its mask, light on (almost) every pixel of its lit left half.
        assert np.all(image[~mask] == 0)
        left = mask & (np.arange(WIDTH) < WIDTH // 2)[None, :]
        assert np.mean(np.any(image[left] > 0, axis=-1)) > 0.95
    fractions = [f for f, _ in calls]
    assert len(calls) == 3 * 2 and fractions == sorted(fractions) and fractions[-1] == 1.0
    assert first.info["cache"] == "miss" and 0 < first.info["relative_noise"] < 1
    assert first.vertex_radiance.shape == (len(skin_sphere.mesh.vertices), 3)
    assert 0 < first.info["visible_vertices"] < len(skin_sphere.mesh.vertices)
    second = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options())
    assert second.info["cache"] == "hit"
    np.testing.assert_array_equal(second.image, image)
    moved = PathTracedMethod().estimate(skin_sphere, camera=_camera(), options=_options())
    assert moved.info["cache"] == "miss"


def test_mitsuba_perspective_sensor_sees_what_the_project_camera_sees():
    # Lit from the camera's side, so every covered pixel gets some light.
    scene = Pipeline().update(
        SceneSettings(
            model="sphere",
            size_mm=20.0,
            resolution=12,
            material="marble",
            shadow_map_resolution=64,
            light=Light(direction=(0.0, -1.0, 0.0)),
        )
    )
    camera = _camera(focal_point=(4.0, 0.0, 3.0))
    estimate = PathTracedMethod().estimate(
        scene, camera=camera, options=_options(sampling="sensor", cache=False, max_depth=128)
    )
    _, mask = render_linear_image(scene.mesh, np.zeros(len(scene.mesh.vertices)), camera, WIDTH, HEIGHT)
    covered = np.any(estimate.image > 0, axis=-1)
    iou = (covered & mask).sum() / (covered | mask).sum()
    mirrored = (covered[:, ::-1] & mask).sum() / (covered[:, ::-1] | mask).sum()
    flipped = (covered[::-1] & mask).sum() / (covered[::-1] | mask).sum()
    assert iou > 0.85 and mirrored < 0.7 and flipped < 0.7


def test_grid_medium_matches_the_homogeneous_medium(skin_sphere):
    homogeneous = PathTracedMethod().estimate(skin_sphere, camera=_camera(), options=_options(spp=8, cache=False))
    grid = PathTracedMethod().estimate(
        skin_sphere, camera=_camera(), options=_options(spp=8, cache=False, medium="grid")
    )
    assert grid.info["medium"].startswith("grid") and homogeneous.info["medium"] == "homogeneous"
    mask = np.any(homogeneous.image > 0, axis=-1)
    ratio = grid.image[mask].mean(axis=0) / homogeneous.image[mask].mean(axis=0)
    # Each mean is over ~200 pixels x 8 samples with ~30% per-pixel noise: a few percent apart at most.
    np.testing.assert_allclose(ratio, 1.0, atol=0.08)


def test_heterogeneous_material_renders_through_a_grid_medium():
    scene = Pipeline().update(
        SceneSettings(
            model="sphere",
            size_mm=20.0,
            resolution=12,
            material="layered",
            shadow_map_resolution=64,
            light=Light(direction=(0.0, -1.0, 1.0)),
        )
    )
    estimate = PathTracedMethod().estimate(scene, camera=_camera(), options=_options(width=16, height=12, cache=False))
    assert estimate.info["medium"].startswith("grid")
    assert np.all(np.isfinite(estimate.image)) and estimate.image.max() > 0


def test_dielectric_boundary_and_point_light_give_light():
    light = Light(kind="point", position=(-80.0, -10.0, 0.0), intensity=3000.0)
    scene = Pipeline().update(
        SceneSettings(
            model="sphere", size_mm=20.0, resolution=12, material="skin1", shadow_map_resolution=64, light=light
        )
    )
    estimate = PathTracedMethod().estimate(
        scene, camera=_camera(), options=_options(width=16, height=12, cache=False, boundary="dielectric")
    )
    assert estimate.info["boundary"].startswith("rough dielectric eta 1.3")
    # Lit from the left: the left half of the disc is brighter than the right.
    image = estimate.image.sum(axis=-1)
    assert image[:, :8].sum() > 3 * image[:, 8:].sum() > 0


def test_without_llvm_the_scalar_variant_renders_through_the_sensor(tmp_path):
    script = """
import plugins.path_traced.mitsuba_env as env
env._LLVM_GLOBS = ()
from plugins.path_traced import PathTracedMethod
from sss_core.geometry.camera import Camera
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
scene = Pipeline().update(SceneSettings(model="sphere", size_mm=20.0, resolution=12, material="skin1",
                                        shadow_map_resolution=64))
estimate = PathTracedMethod().estimate(scene, camera=Camera(position=(0.0, -70.0, 0.0)),
    options=dict(spp=2, pass_spp=1, width=12, height=9, max_depth=64, cache=False))
print(estimate.info["variant"], estimate.info["sampling"], float(estimate.image.sum()) > 0)
"""
    env = {**os.environ, "DRJIT_LIBLLVM_PATH": str(tmp_path / "no-llvm.so")}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split()[-3:] == ["scalar_rgb", "sensor", "True"]


@pytest.mark.parametrize("material", ["marble", "skin1"])
def test_lit_slab_seen_from_above_reflects_what_diffusion_theory_predicts(material):
    from sss_core.medium.material import PRESETS
    from sss_core.medium.optics import total_diffuse_reflectance

    # 100 x 100 x 25 mm, index-matched, lit and seen straight from above: close to a lit half-space.
    scene = Pipeline().update(
        SceneSettings(
            model="slab",
            size_mm=100.0,
            resolution=16,
            material=material,
            light=Light(direction=(0.0, 0.0, 1.0), intensity=2.0),
            shadow_map_resolution=64,
        )
    )
    camera = Camera(position=(0.0, 0.0, 300.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0), view_angle=5.0)
    estimate = PathTracedMethod().estimate(
        scene, camera=camera, options={"spp": 64, "pass_spp": 8, "width": 8, "height": 6, "cache": False}
    )
    sigma_s, sigma_a = np.array(PRESETS[material].sigma_s_prime), np.array(PRESETS[material].sigma_a)
    diffusion = total_diffuse_reflectance(sigma_s / (sigma_s + sigma_a))
    # Radiance times pi over irradiance is the reflectance of a Lambertian surface; the dipole leaves out single
    # scattering and the path tracer solves the full transport, so they agree to within several percent.
    reflectance = estimate.image.reshape(-1, 3).mean(axis=0) * np.pi / 2.0
    np.testing.assert_allclose(reflectance, diffusion, rtol=0.12)


@pytest.mark.parametrize("damage", ["empty", "truncated", "text", "wrong image"])
def test_a_damaged_cached_reference_is_removed_and_rendered_again(skin_sphere, damage):
    camera = _camera()
    first = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options())
    path = first.info["cache_file"]
    good = open(path, "rb").read()
    if damage == "empty":
        open(path, "wb").close()
    elif damage == "truncated":
        open(path, "wb").write(good[: len(good) // 2])
    elif damage == "text":
        open(path, "w").write("not a zip at all\n")
    else:  # a valid npz of the wrong image size, as another version might have left
        with open(path, "wb") as stream:
            np.savez(stream, image=np.zeros((3, 3, 3)), info=np.array("{}"))
    again = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options())
    assert again.info["cache"] == "damaged" and again.info["cache_damaged"]
    assert again.image.shape == (HEIGHT, WIDTH, 3) and np.all(np.isfinite(again.image))
    assert PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options()).info["cache"] == "hit"


def test_the_cache_key_follows_the_camera_through_its_dict(skin_sphere):
    from plugins.path_traced.method import scene_key

    options = PathTracedOptions.from_mapping(_options(), material="skin1")
    key = scene_key(skin_sphere, _camera(), options, "llvm_ad_mono", "3")
    assert key == scene_key(skin_sphere, Camera.from_dict(_camera().to_dict()), options, "llvm_ad_mono", "3")
    assert key != scene_key(skin_sphere, _camera(focal_point=(1.0, 0.0, 0.0)), options, "llvm_ad_mono", "3")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"spp": 1.5}, "spp must be a whole number"),
        ({"spp": True}, "spp must be a whole number"),
        ({"width": 9000}, "width must be a whole number from 1 to 8192"),
        ({"eta": float("nan")}, "eta must be a finite number from 1 to 3"),
        ({"eta": "1.5"}, "eta must be a"),
        ({"roughness": 0}, "roughness must be a finite number from 0.001 to 1"),
        ({"sampling": "random"}, "sampling must be one of pixel-centre, sensor"),
        ({"cache": "yes"}, "cache must be true or false"),
    ],
)
def test_each_bad_option_is_one_sentence(options, message):
    with pytest.raises(SSSInputError, match=message):
        PathTracedOptions.from_mapping(options, material="marble")


def test_the_reference_is_repeatable_for_a_seed_and_changes_with_it(skin_sphere):
    # Mitsuba's samplers are seeded per pass from the seed option, so two renders without the cache are identical.
    camera = _camera()
    first = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options(cache=False))
    second = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options(cache=False))
    assert first.info["cache"] == second.info["cache"] == "off"
    assert first.image.tobytes() == second.image.tobytes()
    assert first.vertex_radiance.tobytes() == second.vertex_radiance.tobytes()
    other = PathTracedMethod().estimate(skin_sphere, camera=camera, options=_options(cache=False, seed=1))
    assert other.image.tobytes() != first.image.tobytes()  # the seed is what fixes it, not a constant image
