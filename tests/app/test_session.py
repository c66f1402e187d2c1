"""Session files on their own (no window): checked whole before any of it is applied, saved atomically."""

from __future__ import annotations

import copy
import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from app.state import AppState, default_settings, direction_from_angles, view_values
from app.state.session import apply_session, read_session, session_data, write_session
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera

from ..refusals import assert_one_sentence_refusal

ROOT = Path(__file__).resolve().parents[2]
CAMERA = Camera(position=(10.0, -120.0, 30.0), focal_point=(0.0, 0.0, 5.0), view_angle=28.0)


def _state() -> AppState:
    state = AppState(default_settings(24))
    state.update_settings(model="sphere", material="veined:marble+ketchup", radiance_model="spreading")
    state.update_light(direction=direction_from_angles(10.0, 60.0), colour=(1.0, 0.5, 0.25))
    state.view.exposure = 1.25
    state.view.slice_position = (0.2, 0.4, 0.6)
    return state


def _good() -> dict:
    return json.loads(json.dumps(session_data(_state(), CAMERA)))


def test_a_saved_session_reads_back_to_the_same_state(tmp_path):
    state = _state()
    path = write_session(tmp_path / "s.json", state, CAMERA)
    session = read_session(path)
    other = AppState()
    apply_session(other, session)
    assert other.settings == state.settings
    assert view_values(other.view) == view_values(state.view)
    assert session.camera == CAMERA
    assert json.loads(path.read_text())["camera"] == CAMERA.to_dict()


def _edit(change):  # type: ignore[no-untyped-def]
    data = _good()
    change(data)
    return data


def _set(path: str, value: object):  # type: ignore[no-untyped-def]
    def change(data: dict) -> None:
        *parents, last = path.split(".")
        for key in parents:
            data = data[key]
        data[last] = value

    return change


def _drop(path: str):  # type: ignore[no-untyped-def]
    def change(data: dict) -> None:
        *parents, last = path.split(".")
        for key in parents:
            data = data[key]
        del data[last]

    return change


#: (name, file content as bytes, or a function of the good data, or a special case; what the sentence says)
MALFORMED = [
    ("not json", b"{not json", "not JSON"),
    ("not utf-8", b'{"format": "sss-explorer-session", "view": {"exposure": "\xff\xfe"}}', "not UTF-8"),
    ("empty file", b"", "not JSON"),
    ("json list", b"[1, 2, 3]", "not an SSS Explorer session"),
    ("nested too deeply", b"[" * 100_000, "nests too deeply"),
    ("too large", b" " * (1 << 20) + b"{}", "too large to be a session file"),
    ("another format", _set("format", "something-else"), "not an SSS Explorer session"),
    ("version 2", _set("version", 2), "version 2"),
    ("unknown top-level key", _set("zoom", 2), r"Unknown session entries \['zoom'\]"),
    ("settings as a list", _set("settings", [1, 2]), "settings must be a table"),
    ("unknown setting", _set("settings.colour", 1), "Unknown scene settings"),
    ("light as a list", _set("settings.light", [0, 0, 1]), "light must be a table"),
    ("light direction as text", _set("settings.light.direction", "up"), "direction must be three numbers"),
    ("light direction zero", _set("settings.light.direction", [0, 0, 0]), "non-zero"),
    ("light intensity negative", _set("settings.light.intensity", -1), "intensity"),
    ("unknown light key", _set("settings.light.size", 3), "Unknown light settings"),
    ("resolution out of range", _set("settings.resolution", 100000), "resolution must be a whole number from 8"),
    ("resolution as text", _set("settings.resolution", "64"), "resolution must be a whole number"),
    ("resolution fractional", _set("settings.resolution", 32.5), "resolution must be a whole number"),
    ("material unknown", _set("settings.material", "jelly"), "Unknown material preset 'jelly'"),
    ("material not text", _set("settings.material", 3), "material must be text"),
    ("material mix without presets", _set("settings.material", "layered:"), "needs two presets"),
    ("material option out of range", _set("settings.material", "marble,eta=-1"), "eta must be a number from 1 to 3"),
    ("neighbourhood 7", _set("settings.neighbourhood", 7), "neighbourhood must be one of 6, 18, 26, 98, 290"),
    ("neighbourhood 125", _set("settings.neighbourhood", 125), "neighbourhood must be one of 6, 18, 26, 98, 290"),
    ("radiance model unknown", _set("settings.radiance_model", "dipole"), "radiance_model must be one of paper, spread"),
    ("radiance model not text", _set("settings.radiance_model", 1), "radiance_model must be one of paper, spreading"),
    ("size negative", _set("settings.size_mm", -5), "size_mm must be a finite number from 0.001 to 1e"),
    ("missing mesh file", _set("settings.model", "/nowhere/missing.ply"), "neither a built-in model"),
    ("exposure as text", _set("view.exposure", "bright"), "exposure must be a number"),
    ("exposure nan", _set("view.exposure", float("nan")), "exposure must be a number"),
    ("slice channel 7", _set("view.slice_channel", 7), "slice_channel must be 0, 1 or 2"),
    ("slice field unknown", _set("view.slice_field", "colour"), "slice_field must be one of"),
    ("slice position two numbers", _set("view.slice_position", [0.5, 0.5]), "slice_position must be three"),
    ("slice position beyond 1", _set("view.slice_position", [0.5, 0.5, 2]), "slice_position must be from 0 to 1"),
    ("show_slices as text", _set("view.show_slices", "yes"), "show_slices must be true or false"),
    ("opacity above 1", _set("view.surface_opacity", 3), "surface_opacity must be from 0 to 1"),
    ("unknown view key", _set("view.zoom", 2), "Unknown view settings"),
    ("view as a list", _set("view", [1]), "view must be a table"),
    ("camera missing keys", _drop("camera.focal_point"), "camera has no focal_point"),
    ("camera as text", _set("camera", "front"), "camera must be a table"),
    ("camera position not finite", _set("camera.position", [1, 2, "x"]), "three finite numbers"),
    ("camera view angle 0", _set("camera.view_angle", 0), "view angle must be 1 to 170"),
]


@pytest.mark.parametrize("name, content, match", MALFORMED, ids=[case[0] for case in MALFORMED])
def test_a_malformed_session_is_one_sentence_and_changes_nothing(tmp_path, name, content, match):
    path = tmp_path / "bad.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(json.dumps(_edit(content), allow_nan=True))
    state = _state()
    before_settings, before_view = state.settings, copy.deepcopy(view_values(state.view))
    with pytest.raises(SSSInputError, match=match) as caught:
        apply_session(state, read_session(path))
    message = str(caught.value)
    assert "\n" not in message and "bad.json" in message and message.endswith(".")
    assert state.settings == before_settings and view_values(state.view) == before_view


@pytest.mark.parametrize("where, match", [("missing.json", "does not exist"), ("folder", "is a folder")])
def test_a_missing_session_file_or_a_folder_is_one_sentence(tmp_path, where, match):
    (tmp_path / "folder").mkdir()
    with pytest.raises(SSSInputError, match=match):
        read_session(tmp_path / where)


def test_a_failing_save_leaves_the_old_session_as_it_was(tmp_path, monkeypatch):
    path = write_session(tmp_path / "s.json", _state(), CAMERA)
    old = path.read_bytes()
    real_replace = os.replace

    def full_disk(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    other = AppState()
    with pytest.raises(SSSInputError, match="disk is full"):
        write_session(path, other, None)
    monkeypatch.setattr(os, "replace", real_replace)
    assert path.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]  # no temporary file left behind
    with pytest.raises(SSSInputError, match="does not exist"):
        write_session(tmp_path / "no-such-folder" / "s.json", other, None)


def test_headless_explorer_with_a_bad_session_prints_one_sentence_and_exits_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_edit(_set("settings.light", [0, 0, 1]))))
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "PYTHONPATH": str(ROOT)}
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    out = subprocess.run([sys.executable, "-m", "app", "--session", str(bad), "--output", str(tmp_path / "x.png")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith("sss-explorer: ") and "no display" not in line]
    assert len(lines) == 1 and "light must be a table" in lines[0], out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "x.png").exists()
    assert_one_sentence_refusal(lines[0], names="light", value="list")


def test_a_session_keeps_its_opacity_whatever_the_slices(tmp_path):
    state = _state()
    state.view.show_slices = True
    state.view.surface_opacity = 1.0  # the person made the surface opaque again over the slices
    path = write_session(tmp_path / "s.json", state, None)
    other = AppState()
    apply_session(other, read_session(path))
    assert other.view.show_slices and other.view.surface_opacity == 1.0
    assert read_session(path).camera is None


def test_a_session_from_before_the_radiance_models_opens_with_the_paper_model(tmp_path):
    data = _good()
    del data["settings"]["radiance_model"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    state = AppState()
    apply_session(state, read_session(path))
    assert state.settings.radiance_model == "paper" and state.settings.model == "sphere"
