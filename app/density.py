"""Computes the picked voxel's path density off the GUI thread: one worker, the newest request wins.

:func:`app.state.path_density.compute_density` takes seconds at R = 64 (a solve
from the picked voxel and a sweep over every path of the graph), so it runs
here, beside the engine, and never holds up the engine's next result. A newer
request replaces a waiting one; the one running finishes and the bridge drops
its answer when it is stale. Qt-free: the callbacks run on the worker thread.

Examples
--------
>>> import threading
>>> import numpy as np
>>> from app.density import DensityRunner
>>> from sss_core.pipeline import run_scene
>>> from sss_core.settings import SceneSettings
>>> scene = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32,
...                                 radiance_model="soft", temperature=0.5))
>>> done, got = threading.Event(), []
>>> runner = DensityRunner(lambda density, ticket: (got.append(density), done.set()), on_error=print)
>>> voxel = int(np.flatnonzero(scene.grid.occupancy)[0])
>>> runner.submit(scene, voxel, 0)
1
>>> done.wait(60), got[0].temperature, got[0].values.shape == scene.grid.shape
(True, 0.5, True)
>>> runner.close()
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable

from app.state.path_density import PathDensity, compute_density
from app.workers import OneSlotWorker
from sss_core.errors import SSSInputError
from sss_core.result import SceneResult


class DensityRunner(OneSlotWorker):
    """One background thread computing path densities (:func:`~app.state.path_density.compute_density`).

    Parameters
    ----------
    on_done : callable
        ``on_done(density, ticket)``.
    on_error : callable
        ``on_error(message, ticket)``: one sentence.
    """

    def __init__(self, on_done: Callable[[PathDensity, int], None], *,
                 on_error: Callable[[str, int], None]) -> None:
        self._on_done = on_done
        self._on_error = on_error
        self._condition = threading.Condition()
        self._pending: tuple[tuple[SceneResult, int, int], int] | None = None
        self._ticket = 0
        self._running = False
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name="sss-density", daemon=True)
        self._thread.start()

    def submit(self, result: SceneResult, voxel: int, channel: int) -> int:
        """Ask for the density of ``voxel`` in ``result`` for ``channel``; returns the ticket (increasing)."""
        with self._condition:
            if self._closed:
                raise RuntimeError("The density runner is closed.")
            self._ticket += 1
            self._pending = ((result, int(voxel), int(channel)), self._ticket)
            self._condition.notify_all()
            return self._ticket

    def close(self) -> None:
        """Take no more requests and drop a waiting one (the running one finishes unseen)."""
        with self._condition:
            self._closed = True
            self._pending = None
            self._condition.notify_all()

    def _loop(self) -> None:
        while True:
            with self._condition:
                while self._pending is None and not self._closed:
                    self._condition.wait()
                if self._closed:
                    break
                (result, voxel, channel), ticket = self._pending  # type: ignore[misc]
                self._pending = None
                self._running = True
            try:
                density = compute_density(result, voxel, channel)
            except SSSInputError as err:
                self._call(self._on_error, str(err), ticket)
            except Exception as err:  # noqa: BLE001 - a failure must not kill the worker or show a traceback
                detail = traceback.format_exception_only(type(err), err)[-1].strip()
                self._call(self._on_error, f"The path density could not be computed ({detail}).", ticket)
            else:
                self._call(self._on_done, density, ticket)
            finally:
                with self._condition:
                    self._running = False
                    self._condition.notify_all()
        # Parked, like the engine's thread (see app.engine.Engine._loop).
        threading.Event().wait()

    @staticmethod
    def _call(callback: Callable[..., None], *args: object) -> None:
        try:
            callback(*args)
        except RuntimeError:
            pass  # the receiver was deleted while this ran (the window closed)
