"""A point light inside the object: a source in the medium, its own seed, against scipy; and what refuses it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from sss_core.commands.cli import main
from sss_core.compare.engine import compare
from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light
from sss_core.pipeline import run_scene
from sss_core.scenes.presets import preset
from sss_core.settings import SceneSettings
from sss_core.solver.graph import scipy_graph

from ..refusals import assert_one_sentence_refusal

CENTRE = Light(kind="point", position=(0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def lamp_in_sphere():
    return run_scene(SceneSettings(model="sphere", size_mm=20.0, resolution=14, light=CENTRE))


def test_the_light_is_one_seed_at_zero_depth_and_the_paths_equal_scipys(lamp_in_sphere):
    result = lamp_in_sphere
    assert result.light_inside and len(result.seeds) == 1
    (seed,) = result.seeds.voxel_index
    assert np.allclose(result.grid.centres([seed])[0], 0.0, atol=result.grid.voxel_size)
    assert result.seeds.initial_depth.tolist() == [0.0] and np.signbit(result.seeds.initial_depth).sum() == 0
    assert not result.shadow_map.lit.any()  # nothing traced: the light is its own seed
    ours = result.paths.depth_by_channel.reshape(3, -1)
    for channel in range(3):
        matrix, nodes = scipy_graph(result.grid.occupancy, result.kappa, result.grid.voxel_size, result.seeds.voxel_index,
                                    result.seeds.initial_depth, channel=channel)
        expected = dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0
        np.testing.assert_allclose(ours[channel, nodes], expected, rtol=1e-9, atol=1e-12)


def test_the_glow_is_brightest_near_the_light_and_even_around_a_centred_one(lamp_in_sphere):
    radiance = lamp_in_sphere.vertex_radiance
    assert (radiance > 0).all()
    # Every vertex of the sphere is 10 mm from the lamp: the same optical path up to metrication and the seed voxel
    # lying up to half a voxel off the centre (a factor 1.6 at 14 voxels across); a lamp 5 mm off is far brighter.
    assert radiance[:, 0].max() / radiance[:, 0].min() < 2.0
    near = run_scene(SceneSettings(model="sphere", size_mm=20.0, resolution=14,
                                   light=Light(kind="point", position=(5.0, 0.0, 0.0))))
    x = near.mesh.vertices[:, 0]
    assert near.vertex_radiance[x > 8, 0].mean() > 3 * near.vertex_radiance[x < -8, 0].mean()


def test_a_light_in_the_bounding_sphere_but_outside_the_object_is_still_refused():
    # The box's corners make its bounding sphere reach past the middle of its faces.
    with pytest.raises(SSSInputError, match="inside the object's bounding sphere.*into the object itself"):
        run_scene(SceneSettings(model="box", resolution=12, light=Light(kind="point", position=(0.0, 0.0, 30.0))))


def test_the_spreading_model_and_the_comparison_methods_refuse_a_light_inside(lamp_in_sphere):
    with pytest.raises(SSSInputError, match="needs the paper model"):
        run_scene(SceneSettings(model="sphere", size_mm=20.0, resolution=14, light=CENTRE, radiance_model="spreading"))
    with pytest.raises(SSSInputError, match=r"comparison methods \(dipole\) model light entering through the surface"):
        compare(lamp_in_sphere, ["dipole"], reference="dijkstra")


def test_the_gpu_backend_refuses_a_light_inside():
    pytest.importorskip("numba_cuda", reason="the gpu extra (numba-cuda) is not installed")
    with pytest.raises(SSSInputError, match="needs the cpu backend"):
        run_scene(SceneSettings(model="box", size_mm=20.0, resolution=8, light=CENTRE, backend="gpu"))


def test_sss_render_draws_a_lamp_inside_and_refuses_the_spreading_model_in_one_line(tmp_path, capsys):
    out = tmp_path / "lamp.png"
    assert main(["render", "--model", "sphere", "--size-mm", "20", "--resolution", "12", "--light", "point",
                 "--light-pos", "0,0,0", "--out", str(out), "--width", "64", "--height", "48"]) == 0
    assert out.stat().st_size > 0
    capsys.readouterr()
    assert main(["render", "--model", "sphere", "--size-mm", "20", "--resolution", "12", "--light", "point",
                 "--light-pos", "0,0,0", "--radiance-model", "spreading", "--out", str(out)]) == 2
    assert_one_sentence_refusal(capsys.readouterr().err, names="spreading")


def test_the_point_inside_preset_is_a_lamp_in_the_bunny():
    lamp = preset("point-inside")
    result = run_scene(lamp.settings_at(24))
    assert result.light_inside and len(result.seeds) == 1
