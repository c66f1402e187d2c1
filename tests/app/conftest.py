"""App tests run the real window on a private X server.

Qt's ``offscreen`` platform cannot host the OpenGL widget of the 3D view
(QOpenGLWidget is unsupported there), so these tests run Qt on X with the
``xcb`` platform, whatever QT_QPA_PLATFORM the caller set: on the display
pytest-xvfb starts for the session, or, when there is none (``--no-xvfb``
without a display), on a private Xvfb started here before any QApplication
exists. Without either the window tests are skipped with that reason.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import replace

import pytest

from app.display import Xvfb

_SERVER: Xvfb | None = None
if os.environ.get("DISPLAY"):
    # pytest-xvfb (a test dependency) has started a virtual display for the whole session: use it, so that the
    # other packages' tests keep the display they were given.
    os.environ["QT_QPA_PLATFORM"] = "xcb"
elif Xvfb.available():
    _SERVER = Xvfb(1600, 1000, end_with_last_client=True)
    _SERVER.start()

HAS_WINDOW = _SERVER is not None or bool(os.environ.get("DISPLAY"))
needs_window = pytest.mark.skipif(not HAS_WINDOW, reason="no X display and no Xvfb to run the window on")

#: Small scenes keep every window test to a second or two.
SMALL = dict(model="sphere", resolution=24, shadow_map_resolution=128)


@pytest.fixture
def small_settings():  # type: ignore[no-untyped-def]
    from app.state import default_settings

    return replace(default_settings(24), **SMALL)


def open_window(qtbot, settings, **kwargs) -> Iterator[object]:  # type: ignore[no-untyped-def]
    """Show the main window on ``settings``, wait for its first result, yield it, close it (for fixtures)."""
    if not HAS_WINDOW:
        pytest.skip("no X display and no Xvfb to run the window on")
    from app.main_window import MainWindow

    win = MainWindow(settings, **kwargs)
    qtbot.addWidget(win)
    win.resize(1000, 700)
    win.show()
    qtbot.waitExposed(win)
    assert win.wait_for_result(120)
    yield win
    win.close()


@pytest.fixture
def window(qtbot, small_settings) -> Iterator[object]:  # type: ignore[no-untyped-def]
    """The main window on a small sphere, shown, with its first result in."""
    yield from open_window(qtbot, small_settings)


def settle(win, timeout_s: float = 60.0) -> None:  # type: ignore[no-untyped-def]
    """Wait until every submitted request is computed and shown."""
    assert win.wait_for_result(timeout_s), "the engine did not finish in time"
