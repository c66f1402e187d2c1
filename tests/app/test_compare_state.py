"""The comparison's state and runner without Qt: choices, accepting and refusing results, cancelling."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np
import pytest

from app.engine import ComparisonRunner
from app.render.layers import difference_values
from app.state import ComparisonRequest, ComparisonState
from sss_core import plugins
from sss_core.compare import compare
from sss_core.pipeline import Pipeline
from sss_core.plugins import MethodEstimate
from sss_core.settings import SceneSettings


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))


def fake_comparison(reference, results, skipped=None):  # type: ignore[no-untyped-def]
    return SimpleNamespace(reference=reference, results=dict.fromkeys(results), skipped=skipped or {})


def test_refresh_keeps_choices_that_still_exist_and_picks_a_reference():
    state = ComparisonState()
    state.refresh_available(["dijkstra", "dipole"])
    assert state.settings.reference == "dipole" and state.settings.methods == ("dijkstra",)
    state.set_method("dipole", True)
    state.set_method("dijkstra", False)
    assert state.settings.methods == ("dipole",)
    state.refresh_available(["dijkstra", "tet-diffusion"])
    assert state.settings.reference == "tet-diffusion" and state.settings.methods == ()


def test_a_result_where_every_method_failed_is_refused_and_the_last_good_one_stays():
    state = ComparisonState()
    good = fake_comparison("ref", ["ref", "a"])
    errors: list[str] = []
    state.error.connect(errors.append)
    state.begin()
    state.accept(good)
    assert state.comparison is good and state.settings.shown == "a" and not state.running
    state.begin()
    state.accept(fake_comparison("ref", ["ref"], {"a": "RuntimeError: boom"}))
    assert state.comparison is good and not state.running
    assert "RuntimeError: boom" in state.note and errors and "boom" in errors[-1]
    # A partial success is taken, and says which method was left out.
    state.begin()
    partial = fake_comparison("ref", ["ref", "b"], {"a": "RuntimeError: boom"})
    state.accept(partial)
    assert state.comparison is partial and state.settings.shown == "b" and "Left out: a" in state.note


def test_runner_cancel_stops_a_method_at_its_next_progress_report(scene, monkeypatch):  # type: ignore[no-untyped-def]
    started, finished = threading.Event(), threading.Event()
    outcome: list[str] = []

    class Reporting:
        name, label = "reporting", "Reports until stopped"

        def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
            for _ in range(3000):
                progress(0.5, "working")
                started.set()
                threading.Event().wait(0.01)
            return MethodEstimate(vertex_radiance=scene.vertex_radiance)

    monkeypatch.setattr(plugins, "_registered", dict(plugins._registered))
    monkeypatch.setattr(plugins, "_instances", dict(plugins._instances))
    plugins.register_method("reporting", Reporting)
    runner = ComparisonRunner(
        lambda comparison, ticket: (outcome.append("done"), finished.set()),
        on_error=lambda message, ticket: (outcome.append(message), finished.set()),
        on_progress=lambda fraction, message, ticket: None,
        on_cancelled=lambda ticket: (outcome.append("cancelled"), finished.set()),
    )
    try:
        runner.submit(ComparisonRequest(scene, ("dijkstra",), "dijkstra"))
        assert finished.wait(60) and outcome == ["done"]
        finished.clear()
        # compare() turns a method's Exception into a skipped method; the cancellation must pass through it.
        runner.submit(ComparisonRequest(scene, ("dijkstra", "reporting"), "dijkstra"))
        assert started.wait(60)
        runner.cancel()
        assert finished.wait(30) and outcome[-1] == "cancelled"
        assert runner.wait_idle(10)
    finally:
        runner.close()


def test_raw_difference_undoes_only_the_scale(scene):  # type: ignore[no-untyped-def]
    class Half:
        name, label = "half", "Half the radiance"

        def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
            return MethodEstimate(vertex_radiance=0.5 * scene.vertex_radiance)

    comparison = compare(scene, ["dijkstra", Half()], reference="dijkstra")
    scaled, _ = difference_values(comparison, "half")
    raw, volume = difference_values(comparison, "half", raw=True)
    lum = scene.vertex_radiance.max(axis=1)
    lit = lum > 1e-2 * lum.max()
    assert np.allclose(scaled[lit], 0.0, atol=1e-9) and np.allclose(raw[lit], -1.0, atol=1e-9)
    assert volume is None  # the method has no volume field
    assert comparison.results["half"].metrics["scale"] == pytest.approx(2.0)  # the comparison itself is unchanged
