"""Single scattering against the path tracer limited to one scattering event.

Mitsuba's volpath counts scattering events, not crossings of a ``null`` boundary: ``max_depth`` 1 gives
only light seen directly (black here), 2 one scattering event, which is what
:func:`sss_core.shading.single_scattering.single_scattering` computes. Measured on this 10 mm skin slab lit
obliquely (4 × 4 pixels at its centre, 1024 spp): depth 2 gave 0.03728 / 0.03259 / 0.02636 against
the function's 0.03741 / 0.03270 / 0.02644 and the closed form's 0.03741 / 0.03271 / 0.02646; depth 3
already gave 1.5-1.7 times as much.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from plugins.path_traced import PathTracedMethod  # noqa: E402
from sss_core.geometry.camera import Camera  # noqa: E402
from sss_core.lighting.light import Light  # noqa: E402
from sss_core.pipeline import Pipeline  # noqa: E402
from sss_core.settings import SceneSettings  # noqa: E402
from sss_core.shading.single_scattering import single_scattering, slab_single_scattering  # noqa: E402


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path / "cache"))


def test_single_scattering_is_the_path_tracer_with_one_scattering_event():
    light = Light(direction=(0.3, 0.0, 1.0))
    scene = Pipeline().update(SceneSettings(model="slab", size_mm=40.0, resolution=8, material="skin1", light=light,
                                            shadow_map_resolution=32))
    camera = Camera(position=(0.0, -20.0, 200.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0),
                    view_angle=3.0)  # 4 × 4 pixels within 2.7 mm of the top face's centre
    sigma_s, sigma_a = scene.material.values
    top = int(np.argmin(np.linalg.norm(scene.mesh.vertices - [0.0, 0.0, 5.0], axis=1)))
    ours = single_scattering(scene.mesh, camera, light, sigma_s_prime=sigma_s, sigma_a=sigma_a)[top]
    view = np.array(camera.position) / np.linalg.norm(camera.position)
    closed = slab_single_scattering(sigma_s / (sigma_s + sigma_a), cos_light=float(light.unit_direction[2]),
                                    cos_view=float(view[2]))
    np.testing.assert_allclose(ours, closed, rtol=0.005)
    options = {"spp": 256, "pass_spp": 64, "width": 4, "height": 4, "max_depth": 2, "cache": False}
    reference = PathTracedMethod().estimate(scene, camera=camera, options=options)
    measured = reference.image.reshape(-1, 3).mean(axis=0)
    # 256 spp on 16 pixels: a standard error near 0.5 %; a missing or doubled factor would be far outside 3 %.
    np.testing.assert_allclose(measured, ours, rtol=0.03)
