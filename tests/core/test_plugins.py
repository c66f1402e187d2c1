"""The comparison-method registry, with faked entry points: nothing here depends on what is installed."""

from __future__ import annotations

import importlib.metadata
import sys
import types
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from sss_core import plugins
from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.plugins import (
    ENTRY_POINT_GROUP,
    ComparisonMethod,
    MethodEstimate,
    ShortestPathMethod,
    available_methods,
    get_method,
    register_method,
)
from sss_core.settings import SceneSettings
from sss_core.warnings import SSSWarning


class GoodMethod:
    name = "good"
    label = "A good method"
    created = 0

    def __init__(self) -> None:
        GoodMethod.created += 1

    def estimate(self, scene: Any, *, camera: Any = None, options: Any = None, progress: Any = None) -> MethodEstimate:
        return MethodEstimate(vertex_radiance=2.0 * scene.vertex_radiance)


class NotAMethod:
    """Has a name but no estimate: fails the Protocol."""

    name = "not-a-method"


def exploding_factory() -> ComparisonMethod:
    raise RuntimeError("the plugin's constructor is broken")


@pytest.fixture
def fake_plugins(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, int]]:
    """Entry points pointing at a module that exists only in sys.modules; counts reads of the metadata."""
    module = types.ModuleType("fake_sss_plugin")
    module.GoodMethod = GoodMethod  # type: ignore[attr-defined]
    module.NotAMethod = NotAMethod  # type: ignore[attr-defined]
    module.exploding_factory = exploding_factory  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fake_sss_plugin", module)
    entry_points = [
        importlib.metadata.EntryPoint("good", "fake_sss_plugin:GoodMethod", ENTRY_POINT_GROUP),
        importlib.metadata.EntryPoint("missing-module", "no_such_module_anywhere:Method", ENTRY_POINT_GROUP),
        importlib.metadata.EntryPoint("not-a-method", "fake_sss_plugin:NotAMethod", ENTRY_POINT_GROUP),
        importlib.metadata.EntryPoint("exploding", "fake_sss_plugin:exploding_factory", ENTRY_POINT_GROUP),
    ]
    calls = {"reads": 0}

    def fake_entry_points(*, group: str) -> list[importlib.metadata.EntryPoint]:
        calls["reads"] += 1
        return [ep for ep in entry_points if ep.group == group]

    monkeypatch.setattr(importlib.metadata, "entry_points", fake_entry_points)
    plugins.clear_method_cache()
    GoodMethod.created = 0
    yield calls
    plugins.clear_method_cache()


@pytest.fixture(scope="module")
def small_scene() -> Any:
    return Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))


def test_listing_reads_the_metadata_once_and_imports_nothing(fake_plugins: dict[str, int]) -> None:
    # Listing a broken plugin must not import it: the warnings-as-errors setting would fail this test if it did.
    names = ["dijkstra", "dijkstra-soft", "dijkstra-spreading", "exploding", "good", "missing-module", "not-a-method"]
    assert available_methods() == names
    assert available_methods() == names
    assert fake_plugins["reads"] == 1
    assert GoodMethod.created == 0


def test_a_plugin_is_loaded_on_first_use_only(fake_plugins: dict[str, int]) -> None:
    first = get_method("good")
    assert isinstance(first, GoodMethod) and isinstance(first, ComparisonMethod)
    assert get_method("good") is first
    assert GoodMethod.created == 1


def test_a_missing_module_gives_a_warning_and_a_clear_error(fake_plugins: dict[str, int]) -> None:
    with pytest.warns(SSSWarning, match="'missing-module'.*failed to load: ModuleNotFoundError"):
        with pytest.raises(SSSInputError, match="could not be loaded"):
            get_method("missing-module")
    assert get_method("good").name == "good"  # the others still work


def test_an_object_that_is_not_a_method_is_refused_with_a_warning(fake_plugins: dict[str, int]) -> None:
    with pytest.warns(SSSWarning, match="does not satisfy the ComparisonMethod protocol"):
        with pytest.raises(SSSInputError, match="'not-a-method' could not be loaded"):
            get_method("not-a-method")


def test_a_constructor_that_raises_gives_a_warning(fake_plugins: dict[str, int]) -> None:
    with pytest.warns(SSSWarning, match="RuntimeError: the plugin's constructor is broken"):
        with pytest.raises(SSSInputError):
            get_method("exploding")


def test_an_unknown_name_lists_the_known_ones(fake_plugins: dict[str, int]) -> None:
    with pytest.raises(SSSInputError, match=r"Unknown comparison method 'nope'; the known ones are dijkstra, dijkstra-soft, dijkstra-spreading, exploding"):
        get_method("nope")


def test_a_plugin_may_not_take_a_builtin_name(monkeypatch: pytest.MonkeyPatch) -> None:
    impostor = importlib.metadata.EntryPoint("dijkstra", "somewhere:Else", ENTRY_POINT_GROUP)
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda *, group: [impostor])
    plugins.clear_method_cache()
    try:
        with pytest.warns(SSSWarning, match="registered more than once"):
            names = available_methods()
        assert names == ["dijkstra", "dijkstra-soft", "dijkstra-spreading"]
        assert isinstance(get_method("dijkstra"), ShortestPathMethod)
    finally:
        plugins.clear_method_cache()


def test_register_method_needs_no_entry_point(fake_plugins: dict[str, int], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(plugins, "_registered", {})
    register_method("scripted", GoodMethod)
    assert "scripted" in available_methods()
    assert isinstance(get_method("scripted"), GoodMethod)
    with pytest.raises(SSSInputError, match="non-empty name"):
        register_method("", GoodMethod)


def test_the_builtin_method_is_the_pipeline_result(small_scene: Any) -> None:
    plugins.clear_method_cache()
    method = get_method("dijkstra")
    seen: list[float] = []
    estimate = method.estimate(small_scene, progress=lambda fraction, message: seen.append(fraction))
    np.testing.assert_array_equal(estimate.vertex_radiance, small_scene.vertex_radiance)
    np.testing.assert_array_equal(estimate.volume_radiance, small_scene.radiance)
    assert "pipeline_solve" in estimate.timings_ms and seen == [1.0]
    with pytest.raises(SSSInputError, match="takes no options"):
        method.estimate(small_scene, options={"eta": 1.3})
