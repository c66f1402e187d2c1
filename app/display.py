"""Whether a window can open here, and a private X server for tests and benchmarks."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time


def has_display() -> bool:
    """True when a Qt window with an OpenGL view can open.

    Windows and macOS always have one. On Linux it needs an X or Wayland
    display; Qt's ``offscreen`` platform does not count, since it cannot host
    the OpenGL widget the 3D view is drawn in.

    Examples
    --------
    >>> import os
    >>> from unittest.mock import patch
    >>> from app.display import has_display
    >>> with patch.dict(os.environ, {"QT_QPA_PLATFORM": "offscreen", "DISPLAY": ":0"}):
    ...     has_display()
    False
    >>> with patch.dict(os.environ, {"QT_QPA_PLATFORM": "xcb", "DISPLAY": ":99"}):
    ...     has_display()
    True
    """
    if os.environ.get("QT_QPA_PLATFORM", "").startswith(("offscreen", "minimal")):
        return False
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Xvfb:
    """A private virtual X server (Debian's ``xvfb``), for running the real window without a screen.

    Examples
    --------
    ``with Xvfb(): ...`` sets ``DISPLAY`` inside the block and stops the server after it.
    """

    def __init__(self, width: int = 1600, height: int = 1000, *, end_with_last_client: bool = False) -> None:
        self.size = (width, height)
        #: Let the server end itself when its last client (this process's Qt) disconnects, so it never outlives
        #: the process and never dies before Qt lets go of it.
        self.end_with_last_client = end_with_last_client
        self.process: subprocess.Popen[bytes] | None = None
        self._old: dict[str, str | None] = {}

    @staticmethod
    def available() -> bool:
        return shutil.which("Xvfb") is not None

    def start(self) -> str:
        if not self.available():
            raise RuntimeError("Xvfb is not installed; install the 'xvfb' package or run with a display.")
        read, write = os.pipe()
        self.process = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write), "-screen", "0", f"{self.size[0]}x{self.size[1]}x24", "-nolisten", "tcp",
             *(["-terminate"] if self.end_with_last_client else [])],
            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        os.close(write)
        number = b""
        deadline = time.monotonic() + 20
        with os.fdopen(read, "rb") as pipe:
            while not number.endswith(b"\n") and time.monotonic() < deadline:
                chunk = pipe.read(1)
                if not chunk:
                    break
                number += chunk
        if not number.strip():
            self.stop()
            raise RuntimeError("Xvfb did not start.")
        display = f":{number.decode().strip()}"
        for key, value in (("DISPLAY", display), ("QT_QPA_PLATFORM", "xcb")):
            self._old[key] = os.environ.get(key)
            os.environ[key] = value
        return display

    def stop(self) -> None:
        for key, value in self._old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        self._old.clear()
        if self.process is not None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
            self.process = None

    def __enter__(self) -> Xvfb:
        self.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop()
