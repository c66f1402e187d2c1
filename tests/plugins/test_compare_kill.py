"""Killing ``sss compare`` while fTetWild runs leaves no fTetWild worker behind (a real process, real signals)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("pytetwild")
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to see child processes")

ROOT = Path(__file__).resolve().parents[2]
# fTetWild on the undecimated 56k-face bunny at its own stopping energy: minutes of work (bounded memory), so it
# is surely still running when the parent is killed and for the seconds the test then watches.
COMMAND = [sys.executable, "-m", "sss_core.commands.cli", "compare", "--model", "bunny", "--resolution", "8",
           "--shadow-map", "32", "--method", "tet-diffusion", "--method-option", "tet-diffusion.target_faces=0",
           "--method-option", "tet-diffusion.stop_energy=10", "--method-option", "tet-diffusion.use_cache=false"]


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            command = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        parent = int(stat.rsplit(")", 1)[1].split()[1])
        if parent == pid and b"ftetwild_worker" in command:
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has ended; only its exit status is left for a reaper


def _as_from_a_terminal() -> None:
    """In the child before it runs: SIGINT handled and unblocked, as a shell gives a command it starts.

    Whatever the test process inherited or a library in it set (an ignored or blocked SIGINT passes to its
    children, and Python then leaves it ignored) must not decide what Ctrl-C does to the command under test.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL], ids=["TERM", "INT", "KILL"])
def test_no_ftetwild_worker_outlives_a_killed_compare(signum: int, tmp_path: Path) -> None:
    env = {**os.environ, "SSS_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    parent = subprocess.Popen(COMMAND, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              preexec_fn=_as_from_a_terminal)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while not workers and time.monotonic() < deadline and parent.poll() is None:
            time.sleep(0.2)
            workers = _children(parent.pid)
        assert workers, "fTetWild's worker never started: " + (parent.stderr.read().decode() if parent.poll() else "")
        parent.send_signal(signum)
        code = parent.wait(timeout=30)
        assert code != 0
        if signum != signal.SIGKILL:
            # Not killed outright: it stopped its child itself and said so in one line, with no traceback.
            errors = parent.stderr.read().decode() if parent.stderr else ""
            assert "Traceback" not in errors and "sss: interrupted." in errors
        deadline = time.monotonic() + 5
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(pid) for pid in workers), "the fTetWild worker outlived sss compare"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for pid in [*workers, *_children(parent.pid)]:  # an orphan (the failure tested for) has a new parent
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
