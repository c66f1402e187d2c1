"""The background engine: newest request wins, errors come back as messages."""

from __future__ import annotations

import threading
from dataclasses import replace

from app.engine import Engine
from app.state import direction_from_angles
from sss_core.lighting.light import Light
from sss_core.settings import SceneSettings

SMALL = SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64)


def test_stale_requests_are_dropped_and_the_newest_wins():
    results, done = [], threading.Event()
    engine = Engine(lambda result, ticket: (results.append((ticket, result)), done.set()))
    try:
        engine.submit(SMALL)
        assert engine.wait_idle(120)
        lights = [replace(SMALL, light=Light(direction=direction_from_angles(a, 20.0))) for a in range(0, 200, 10)]
        tickets = [engine.submit(settings) for settings in lights]
        assert engine.wait_idle(120)
    finally:
        engine.close()
    applied = [ticket for ticket, _ in results]
    assert applied == sorted(applied)
    assert applied[-1] == tickets[-1]
    assert results[-1][1].settings == lights[-1]
    # Twenty requests made back to back while the worker is busy cannot all run.
    assert engine.dropped > 0 and len(results) < 1 + len(lights)
    recomputed = set(results[-1][1].recomputed)
    assert {"shadow", "seeds", "solve", "shade"} <= recomputed and not {"mesh", "grid"} & recomputed


def test_bad_input_comes_back_as_a_message_and_the_engine_keeps_working(tmp_path):
    bad = tmp_path / "broken.ply"
    bad.write_text("this is not a mesh\n")
    errors, results = [], []
    engine = Engine(lambda result, ticket: results.append(result),
                    on_error=lambda message, settings, ticket: errors.append((message, settings)))
    try:
        engine.submit(replace(SMALL, model=str(bad)))
        assert engine.wait_idle(120)
        engine.submit(SMALL)
        assert engine.wait_idle(120)
    finally:
        engine.close()
    assert len(errors) == 1 and "broken.ply" in errors[0][0]
    assert errors[0][0].endswith(".") and "Traceback" not in errors[0][0]
    assert len(results) == 1 and results[0].settings == SMALL


def test_a_stale_request_is_abandoned_before_heavy_stages_but_light_ones_finish():
    import threading

    from app.engine import HEAVY_STAGES, Engine
    from sss_core.pipeline import Pipeline
    from sss_core.settings import SceneSettings

    gate = threading.Event()
    results = []

    class GatedPipeline(Pipeline):
        def update(self, settings, *, should_stop=None):
            gate.wait(60)  # hold the first request until a second one is queued
            return super().update(settings, should_stop=should_stop)

    engine = Engine(on_result=lambda result, ticket: results.append(ticket), pipeline=GatedPipeline())
    try:
        first = engine.submit(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
        second = engine.submit(SceneSettings(model="sphere", resolution=14, shadow_map_resolution=32))
        assert second > first
        gate.set()
        assert engine.wait_idle(120)
        # The first was either dropped unseen or abandoned at its mesh stage; only the newest is shown.
        assert results == [second]
        assert "mesh" in HEAVY_STAGES and "solve" not in HEAVY_STAGES
        assert engine.dropped + engine.abandoned == 1
    finally:
        engine.close()
