"""Objects that move: deformers and their inverses, the merging blobs, frames through the pipeline."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

import sss_core
from sss_core.errors import SSSInputError
from sss_core.geometry.deform import DEFORMERS, Deformation, bend
from sss_core.geometry.mesh import check_and_repair, is_closed_and_oriented, scale_to_mm
from sss_core.geometry.models import load_blobs, load_model, load_torus
from sss_core.geometry.voxelize import VoxelGrid, solid_voxelize
from sss_core.medium.material import MaterialSpec, build_material
from sss_core.pipeline import Pipeline
from sss_core.scenes.animation import (
    FRAME_MODEL,
    Animation,
    AnimationSpec,
    benchmark_animation,
    occupancy_components,
    update_frame,
)
from sss_core.settings import SceneSettings
from sss_core.solver.graph import scipy_graph

SMALL = SceneSettings(resolution=16, shadow_map_resolution=64)


@pytest.fixture(scope="module")
def bunny_mm():
    return scale_to_mm(load_model("bunny"), size_mm=50.0)


def _times(speed: float = 0.5) -> list[float]:
    # Quarter cycles hit every deformer's extremes (largest strength, both signs).
    return [k / (8 * speed) for k in range(8)]


@pytest.mark.parametrize("name", list(DEFORMERS))
def test_deformers_keep_the_bunny_closed_outward_and_moving(bunny_mm, name):
    deformation = Deformation.for_mesh(bunny_mm, name, amplitude=DEFORMERS[name].max_amplitude, speed=0.5)
    moved_by = []
    for time in _times():
        moved = deformation.apply(bunny_mm, time)
        assert is_closed_and_oriented(moved)
        assert moved.volume() > 0
        assert check_and_repair(moved).notes == ()  # nothing to flip or repair
        moved_by.append(float(np.abs(moved.vertices - bunny_mm.vertices).max()))
    assert max(moved_by) > 2.0  # mm: it really moves


@pytest.mark.parametrize("name", list(DEFORMERS))
def test_the_jacobian_determinant_stays_positive_at_the_largest_amplitude(name):
    rng = np.random.default_rng(3)
    half = np.array([25.0, 18.0, 22.0])
    points = rng.uniform(-half, half, (500, 3))
    deformation = Deformation(name, DEFORMERS[name].max_amplitude, 0.5, (0.0, 0.0, 0.0), tuple(half))
    step = 1e-4
    for time in _times():
        columns = [(deformation.forward(points + step * e, time) - deformation.forward(points - step * e, time))
                   / (2 * step) for e in np.eye(3)]
        determinant = np.linalg.det(np.stack(columns, axis=-1))
        assert determinant.min() > 0.05


def test_squash_twist_and_wave_keep_the_volume_and_bend_follows_its_jacobian(bunny_mm):
    rest = bunny_mm.volume()
    squashed = Deformation.for_mesh(bunny_mm, "squash", amplitude=0.5, speed=1.0).apply(bunny_mm, 0.25)
    assert np.ptp(squashed.vertices[:, 2]) == pytest.approx(1.5 * np.ptp(bunny_mm.vertices[:, 2]))
    assert np.ptp(squashed.vertices[:, 0]) == pytest.approx(np.ptp(bunny_mm.vertices[:, 0]) / np.sqrt(1.5))
    assert squashed.volume() == pytest.approx(rest, rel=1e-9)  # linear with det 1: exact
    for name in ("twist", "wave"):
        moved = Deformation.for_mesh(bunny_mm, name, speed=1.0).apply(bunny_mm, 0.25)
        assert moved.volume() == pytest.approx(rest, rel=5e-3)  # det 1; flat triangles on curved paths
    # bend: det J = 1 - k x, so the volume changes by -k times the first moment of x.
    bent = Deformation.for_mesh(bunny_mm, "bend", amplitude=0.5, speed=1.0)
    k = 0.5 / (np.ptp(bunny_mm.vertices, axis=0).max() / 2)
    centroid_x = _centroid(bunny_mm)[0] - bent.centre[0]
    assert bent.apply(bunny_mm, 0.25).volume() == pytest.approx(rest * (1 - k * centroid_x), rel=5e-3)


def _centroid(mesh):
    tri = mesh.vertices[mesh.faces]
    volumes = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    return (volumes[:, None] * tri.sum(axis=1) / 4.0).sum(axis=0) / volumes.sum()


@pytest.mark.parametrize("name", list(DEFORMERS))
@pytest.mark.parametrize("fraction", [0.3, 1.0])
def test_the_inverse_undoes_the_deformation(name, fraction):
    rng = np.random.default_rng(11)
    half = (20.0, 30.0, 25.0)
    points = rng.uniform(-1.0, 1.0, (400, 3)) * half + (3.0, -2.0, 1.0)
    deformation = Deformation(name, fraction * DEFORMERS[name].max_amplitude, 0.7, (3.0, -2.0, 1.0), half)
    for time in (0.0, 0.13, 0.36, 0.9):
        there = deformation.forward(points, time)
        np.testing.assert_allclose(deformation.inverse(there, time), points, atol=1e-9)
        np.testing.assert_allclose(deformation.forward(deformation.inverse(points, time), time), points, atol=1e-9)
        if time > 0:
            assert np.abs(there - points).max() > 0.1


def test_bend_is_stable_at_tiny_curvatures():
    points = np.array([[3.0, 1.0, 20.0], [-4.0, 0.0, -10.0]])
    for time in (1e-9, 1e-13):
        np.testing.assert_allclose(bend(points, time, amplitude=0.5), points, atol=1e-6)
        np.testing.assert_allclose(bend(bend(points, time), time, inverse=True), points, atol=1e-12)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (dict(deformer="melt"), "Unknown deformer 'melt'; use one of twist, bend, squash, wave"),
        (dict(deformer="twist", amplitude=3.0), "twist amplitude must be a number from -1.5 to 1.5"),
        (dict(deformer="squash", amplitude=float("nan")), "squash amplitude"),
        (dict(model="dragon"), "Dragon .* may not be animated"),
        (dict(model="/data/scans/happy_buddha.ply"), "Buddha .* may not be animated"),
        (dict(kind="sequence", path="/data/dragon_frames"), "Dragon .* may not be animated"),
        (dict(model="blobs"), "move on their own"),
        (dict(kind="blobs", amplitude=0.2), "amplitude applies to deformers only"),
        (dict(kind="sequence"), "needs a path"),
        (dict(kind="sequence", path="x", speed=1.0), "frame rate, not a speed"),
        (dict(kind="spin"), "Unknown animation kind 'spin'"),
        (dict(fps=0.0), "frame rate"),
        (dict(n_frames=0), "number of frames"),
        (dict(speed=-1.0), "speed must be a non-negative"),
    ],
)
def test_bad_specs_are_refused_in_one_sentence(spec, message):
    with pytest.raises(SSSInputError, match=message):
        AnimationSpec(**spec)


def test_frames_run_the_whole_pipeline_at_the_rest_voxel_size():
    settings = replace(SMALL, material="veined")
    animation = Animation.from_settings(AnimationSpec(model="torus", deformer="bend", n_frames=4, fps=4.0), settings)
    h = animation.rest_mesh.longest_side / settings.resolution
    pipeline = Pipeline()
    shapes = set()
    for index in range(animation.n_frames):
        result = update_frame(pipeline, settings, animation.frame(index))
        assert result.grid.voxel_size == pytest.approx(h)
        assert result.recomputed == ("mesh", "grid", "material", "kappa", "medium", "shadow", "seeds", "solve", "shade")
        assert result.settings.model == FRAME_MODEL
        shapes.add(result.grid.shape)
    assert len(shapes) > 1  # the grid follows the bent bounding box, the voxel size stays
    # The frame does not replace the still model of the same name, and a still update is a still update.
    still = pipeline.update(replace(settings, model="torus"))
    assert still.grid.voxel_size == pytest.approx(h) and still.mesh.vertices.shape == animation.rest_mesh.vertices.shape
    np.testing.assert_allclose(still.mesh.vertices, animation.rest_mesh.vertices)


def test_the_same_frame_again_is_a_new_mesh_but_a_light_change_is_not():
    animation = Animation.from_settings(AnimationSpec(model="sphere", deformer="twist", n_frames=2), SMALL)
    pipeline = Pipeline()
    first = update_frame(pipeline, SMALL, animation.frame(1))
    relit = pipeline.update(replace(first.settings, light=replace(SMALL.light, direction=(0.0, -1.0, 0.2))))
    assert relit.recomputed == ("shadow", "seeds", "solve", "shade")


def test_veins_move_with_the_object():
    settings = replace(SMALL, resolution=20)
    spec = MaterialSpec.parse("veined:marble+ketchup")
    animation = Animation.from_settings(AnimationSpec(model="box", deformer="twist", amplitude=1.2, n_frames=4),
                                        settings)
    frame = animation.frame(1)
    grid = solid_voxelize(frame.mesh_mm, resolution=20, voxel_size=frame.voxel_size(20))
    moving = build_material(grid, spec, rest_position=frame.rest_position)
    still = build_material(grid, spec)
    occupied = np.flatnonzero(grid.occupancy)
    assert not np.allclose(moving.sigma_a.reshape(-1, 3)[occupied], still.sigma_a.reshape(-1, 3)[occupied])
    # Each deformed voxel holds exactly the rest material at its rest position: a one-voxel grid put there.
    rng = np.random.default_rng(5)
    for index in rng.choice(occupied, 25, replace=False):
        rest_point = frame.rest_position(grid.centres(np.array([index])))[0]
        single = np.zeros((3, 3, 3), dtype=bool)
        single[1, 1, 1] = True
        probe = build_material(VoxelGrid(single, rest_point - grid.voxel_size, grid.voxel_size), spec)
        np.testing.assert_allclose(moving.sigma_a.reshape(-1, 3)[index], probe.sigma_a[1, 1, 1], rtol=1e-12)
        np.testing.assert_allclose(moving.sigma_s_prime.reshape(-1, 3)[index], probe.sigma_s_prime[1, 1, 1],
                                   rtol=1e-12)


def test_homogeneous_materials_ignore_the_rest_position():
    grid = solid_voxelize(scale_to_mm(load_torus(), size_mm=20.0), resolution=16)
    spec = MaterialSpec.parse("skin1")
    moved = build_material(grid, spec, rest_position=lambda points: points + 100.0)
    np.testing.assert_array_equal(moved.sigma_a, build_material(grid, spec).sigma_a)
    with pytest.raises(SSSInputError, match="rest-position map"):
        build_material(grid, MaterialSpec.parse("veined"), rest_position=lambda points: points[:, :2])


def test_the_blobs_merge_and_split_again():
    animation = Animation.from_settings(AnimationSpec(kind="blobs", n_frames=8), SMALL)
    pipeline = Pipeline()
    components = []
    for index in range(animation.n_frames):
        frame = animation.frame(index)
        assert is_closed_and_oriented(frame.mesh_mm) and frame.mesh_mm.volume() > 0
        components.append(occupancy_components(update_frame(pipeline, SMALL, frame).grid))
    collapsed = [c for i, c in enumerate(components) if i == 0 or c != components[i - 1]]
    assert collapsed == [2, 1, 2], components


@pytest.mark.parametrize("phase", np.linspace(0.0, 1.0, 9))
def test_every_blob_phase_is_a_clean_closed_surface(phase):
    mesh = load_blobs(phase=float(phase), spacing=0.2)
    assert is_closed_and_oriented(mesh) and mesh.volume() > 0


def test_the_blobs_model_is_the_rest_frame_and_renders_still(tmp_path):
    from sss_core.commands.cli import main

    np.testing.assert_array_equal(load_model("blobs").vertices, load_blobs(phase=0.0).vertices)
    code = main(["render", "--model", "blobs", "--resolution", "16", "--shadow-map", "64",
                 "--json", str(tmp_path / "blobs.json")])
    assert code == 0
    assert (tmp_path / "blobs.json").is_file()


def test_the_solver_equals_scipy_on_a_deformed_heterogeneous_frame():
    settings = replace(SMALL, model="bunny", resolution=20, material="veined:marble+ketchup")
    animation = Animation.from_settings(AnimationSpec(model="bunny", deformer="twist", amplitude=1.0, n_frames=4),
                                        settings)
    result = update_frame(Pipeline(), settings, animation.frame(1))
    grid, seeds = result.grid, result.seeds
    assert not result.material.homogeneous and len(seeds) > 0
    ours = result.paths.depth_by_channel.reshape(3, -1)
    for channel in range(3):
        matrix, nodes = scipy_graph(grid.occupancy, result.kappa, grid.voxel_size, seeds.voxel_index,
                                    seeds.initial_depth, neighbourhood=settings.neighbourhood,
                                    channel=channel)
        expected = dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0
        mine = ours[channel, nodes]
        assert np.array_equal(np.isfinite(mine), np.isfinite(expected))
        finite = np.isfinite(expected)
        np.testing.assert_allclose(mine[finite], expected[finite], rtol=1e-9, atol=1e-12)


def test_frames_by_time_and_the_default_speed_loop():
    animation = Animation(AnimationSpec(model="sphere", deformer="wave", n_frames=10, fps=5.0))
    assert animation.duration_s == 2.0 and animation.speed == 0.5
    np.testing.assert_allclose(animation.frame(time_s=animation.duration_s).mesh_mm.vertices,
                               animation.frame(0).mesh_mm.vertices, atol=1e-9)  # one cycle: it loops
    assert animation.frame(time_s=0.45).index == 2
    with pytest.raises(SSSInputError, match="frame number must be 0 to 9"):
        animation.frame(10)
    framing = animation.framing_box()
    assert np.all(framing.bounds[0] < animation.rest_mesh.bounds[0])


def test_benchmark_reports_per_frame_figures():
    row = benchmark_animation(SMALL, AnimationSpec(model="sphere", deformer="squash", n_frames=3))
    assert row["frames"] == 3 and len(row["frame_ms"]) == 3 and row["components"] == [1, 1, 1]
    assert row["min_frame_ms"] <= row["median_frame_ms"] <= row["max_frame_ms"]
    assert {"grid", "solve"} <= set(row["median_stage_ms"])


def test_the_flat_namespace_gives_every_public_name():
    for name in sss_core.__all__:
        assert getattr(sss_core, name) is not None
    assert sss_core.Animation is Animation
    with pytest.raises(AttributeError):
        sss_core.not_a_name  # noqa: B018
