"""The line probe against fields whose values along a line are known, its refusals, and its CSV round trip."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sss_core.analysis.probe import probe_line, scene_fields
from sss_core.compare import compare
from sss_core.errors import SSSInputError
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.outputs.tables import write_csv
from sss_core.pipeline import run_scene
from sss_core.plugins import MethodEstimate
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

H = 0.5  # mm per voxel


def box_grid() -> VoxelGrid:
    """A 10 x 8 x 6 block of occupied voxels with one empty voxel of padding, origin at (-1, -1, -1) mm."""
    return VoxelGrid(np.pad(np.ones((10, 8, 6), bool), 1), np.full(3, -1.0), H)


def linear_field(grid: VoxelGrid) -> np.ndarray:
    """Channel c holds (c + 1) + x + 2y - z at each voxel centre (mm): trilinear interpolation is exact for it."""
    i, j, k = np.indices(grid.shape)
    x, y, z = (grid.origin[a] + n * H for a, n in enumerate((i, j, k)))
    return np.stack([(c + 1) + x + 2 * y - z for c in range(3)], axis=-1)


def exact(points: np.ndarray) -> np.ndarray:
    x, y, z = points.T
    return np.stack([(c + 1) + x + 2 * y - z for c in range(3)], axis=-1)


def test_linear_samples_equal_the_field_along_a_line_through_the_box() -> None:
    grid = box_grid()
    # Inside the block by more than one voxel at both ends: every sample has its eight corners occupied.
    start, end = np.array([0.2, 0.1, 0.3]), np.array([3.1, 2.0, 1.2])
    probe = probe_line(grid, {"f": linear_field(grid)}, start, end, samples=37)
    assert probe.inside.all() and len(probe.distance_mm) == 37
    assert probe.distance_mm[-1] == pytest.approx(np.linalg.norm(end - start))
    np.testing.assert_allclose(probe.points[0], start)
    np.testing.assert_allclose(probe.points[-1], end)
    np.testing.assert_allclose(probe.values["f"], exact(probe.points), atol=1e-12)


def test_nearest_samples_take_the_holding_voxel() -> None:
    grid = box_grid()
    probe = probe_line(grid, {"f": linear_field(grid)}, (0.2, 0.1, 0.3), (3.1, 2.0, 1.2), samples=11,
                       interpolation="nearest")
    centres = grid.origin + grid.voxel_of(probe.points) * H
    np.testing.assert_allclose(probe.values["f"], exact(centres), atol=1e-12)


def test_outside_the_object_and_where_the_field_has_no_value_the_samples_are_nan() -> None:
    grid = box_grid()
    field = linear_field(grid)
    field[6:, ...] = np.inf  # "unreached" beyond x = 2 mm
    probe = probe_line(grid, {"f": field}, (-2.0, 1.0, 1.0), (6.0, 1.0, 1.0), samples=81)
    x = probe.points[:, 0]
    assert not probe.inside[x < -0.8].any() and probe.inside[(x > 0) & (x < 3.5)].all()
    assert np.isnan(probe.values["f"][~probe.inside]).all()
    reached = (x >= -0.5) & (x <= 1.5)  # cells whose eight corners all hold a value
    np.testing.assert_allclose(probe.values["f"][reached], exact(probe.points[reached]), atol=1e-9)
    assert np.isnan(probe.values["f"][probe.inside & (x > 2.3)]).all()


@pytest.mark.parametrize(("start", "end", "kwargs", "message"), [
    ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), {}, "starts and ends at the same point"),
    ((50.0, 50.0, 50.0), (60.0, 50.0, 50.0), {}, "does not pass through the object"),
    ((-5.0, -5.0, -5.0), (-5.0, 9.0, -5.0), {}, "does not pass through the object"),
    ((0.0, 0.0, math.nan), (1.0, 1.0, 1.0), {}, "three finite coordinates"),
    ((0.0, 0.0), (1.0, 1.0, 1.0), {}, "three finite coordinates"),
    ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), {"samples": 1}, "2 to 100000 samples"),
    ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), {"interpolation": "cubic"}, "'linear' or 'nearest'"),
])
def test_bad_lines_are_one_sentence(start: Any, end: Any, kwargs: dict[str, Any], message: str) -> None:
    grid = box_grid()
    with pytest.raises(SSSInputError, match=message):
        probe_line(grid, {"f": linear_field(grid)}, start, end, **kwargs)


def test_a_field_off_the_grid_is_refused() -> None:
    with pytest.raises(SSSInputError, match="a probe needs"):
        probe_line(box_grid(), {"f": np.zeros((3, 3, 3, 3))}, (0, 0, 0), (1, 1, 1))


@pytest.fixture(scope="module")
def scene() -> SceneResult:
    return run_scene(SceneSettings(model="box", size_mm=10.0, resolution=12, shadow_map_resolution=64))


class Tripled:
    name, label = "tripled", "three times the shortest-path radiance"

    def estimate(self, scene: SceneResult, **_: Any) -> MethodEstimate:
        return MethodEstimate(vertex_radiance=3.0 * scene.vertex_radiance, volume_radiance=3.0 * scene.radiance)


def test_scene_fields_sample_d_radiance_kappa_and_the_compared_methods(scene: SceneResult) -> None:
    comparison = compare(scene, [Tripled(), "dijkstra"], reference="tripled")
    lower, upper = scene.mesh.bounds
    probe = probe_line(scene.grid, scene_fields(scene, comparison), lower - 1.0, upper + 1.0, samples=64,
                       interpolation="nearest")
    assert set(probe.values) == {"optical_depth", "radiance", "kappa", "radiance:tripled", "radiance:dijkstra"}
    inside = probe.inside
    ijk = scene.grid.voxel_of(probe.points[inside])
    depth = scene.paths.optical_depth[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    np.testing.assert_allclose(probe.values["optical_depth"][inside], depth)
    np.testing.assert_allclose(probe.values["radiance"][inside], np.exp(-depth))
    np.testing.assert_allclose(probe.values["kappa"][inside], np.broadcast_to(scene.attenuation, depth.shape))
    # dijkstra after its best scale factor onto the tripled reference lies on the reference.
    np.testing.assert_allclose(probe.values["radiance:dijkstra"][inside], probe.values["radiance:tripled"][inside])
    assert np.isnan(probe.values["radiance:tripled"][~inside]).all()


def test_the_samples_round_trip_through_csv(scene: SceneResult, tmp_path: Path) -> None:
    lower, upper = scene.mesh.bounds
    probe = probe_line(scene.grid, scene_fields(scene), lower - 1.0, upper + 1.0, samples=50)
    path = write_csv(tmp_path / "probe.csv", probe.rows(), probe.columns())
    with path.open(newline="") as handle:
        read = list(csv.DictReader(handle))
    assert len(read) == 50 and list(read[0]) == list(probe.columns())
    for row, sample in zip(read, probe.rows(), strict=True):
        for column in probe.columns():
            if column == "inside":
                assert row[column] == str(sample[column])
            elif math.isnan(sample[column]):
                assert row[column] == ""
            else:
                assert float(row[column]) == sample[column]  # every digit
    assert "optical_depth_red" in read[0] and "kappa_blue" in read[0]
