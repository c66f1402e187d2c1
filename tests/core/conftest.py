from __future__ import annotations

import pytest

from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings


@pytest.fixture(scope="session")
def bunny_result() -> SceneResult:
    """The bunny at a small resolution, lit from the left."""
    from sss_core.lighting.light import Light

    return Pipeline().update(SceneSettings(model="bunny", resolution=32, shadow_map_resolution=256,
                                           light=Light(direction=(-1.0, 0.0, 0.0))))
