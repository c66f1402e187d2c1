"""The one on-disk cache: where it lives, keys, atomic writes, and damaged entries removed and rebuilt."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from sss_core import cache
from sss_core.warnings import SSSWarning


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_the_environment_variable_overrides_the_user_cache_folder(cache_dir: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import platformdirs

    assert cache.cache_root() == cache_dir and cache.cache_folder("tets") == cache_dir / "tets"
    monkeypatch.delenv(cache.ENV_VAR)
    assert cache.cache_root() == Path(platformdirs.user_cache_path("sss-explorer"))


def test_keys_change_with_every_input() -> None:
    base = cache.cache_key(np.arange(3.0), {"a": 1}, "v1")
    assert base == cache.cache_key(np.arange(3.0), {"a": 1}, "v1")
    others = {
        cache.cache_key(np.arange(3.0).astype(np.float32), {"a": 1}, "v1"),  # dtype
        cache.cache_key(np.arange(3.0).reshape(3, 1), {"a": 1}, "v1"),  # shape
        cache.cache_key(np.arange(3.0), {"a": 2}, "v1"),
        cache.cache_key(np.arange(3.0), {"a": 1}, "v2"),
    }
    assert base not in others and len(others) == 4


def test_a_written_entry_reads_back_and_leaves_no_temporary_file(cache_dir: Path) -> None:
    path = cache.write_npz("demo", "key", {"values": np.arange(4.0), "count": np.int64(4)})
    assert path.status == "stored" and path.path == cache_dir / "demo" / "key.npz"
    found = cache.read_npz("demo", "key", required={"values": 1, "count": 0})
    assert found.status == "hit" and found.arrays is not None
    np.testing.assert_array_equal(found.arrays["values"], np.arange(4.0))
    # A second writer (another process building the same entry) keeps the first one and is handed its arrays.
    later = cache.write_npz("demo", "key", {"values": np.arange(5.0), "count": np.int64(5)})
    assert later.status == "kept" and later.path == path.path and int(later.arrays["count"]) == 4
    found = cache.read_npz("demo", "key", required={"values": 1, "count": 0})
    assert found.arrays is not None and int(found.arrays["count"]) == 4
    assert sorted(p.name for p in (cache_dir / "demo").iterdir()) == ["key.npz"]
    assert cache.read_npz("demo", "other", required={}).status == "miss"


def _zip_without_arrays() -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("readme.txt", "a zip, but no arrays in it")
    return buffer.getvalue()


def _npz(**arrays: object) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        pytest.param(b"", "EOFError|ValueError", id="empty"),
        pytest.param("truncated", "BadZipFile|EOFError|ValueError|Error", id="truncated"),
        pytest.param(b"not an npz at all\n", "ValueError|pickle", id="text"),
        pytest.param(_zip_without_arrays(), "lacks values", id="zip-without-arrays"),
        pytest.param(_npz(other=np.zeros(3)), "lacks values", id="wrong-arrays"),
        pytest.param(_npz(values=np.zeros((2, 2))), "2 dimensions, not 1", id="wrong-shape"),
        pytest.param(_npz(values=np.array([1.0, np.nan])), "NaN", id="refused-by-the-check"),
    ],
)
def test_a_damaged_entry_is_removed_and_reported(cache_dir: Path, content: bytes | str, reason: str) -> None:
    path = cache.write_npz("demo", "key", {"values": np.arange(100.0)}).path
    assert path is not None
    if content == "truncated":
        content = path.read_bytes()[: path.stat().st_size // 2]
    assert isinstance(content, bytes)
    path.write_bytes(content)

    def finite(arrays: dict[str, np.ndarray]) -> None:
        if not np.all(np.isfinite(arrays["values"])):
            raise ValueError("NaN in the values")

    found = cache.read_npz("demo", "key", required={"values": 1}, check=finite)
    assert found.status == "damaged" and found.arrays is None
    assert any(part in found.reason for part in reason.split("|")), found.reason
    assert not path.exists()  # removed, so the caller's rebuild is written in its place
    assert cache.read_npz("demo", "key", required={"values": 1}).status == "miss"


def test_an_unwritable_cache_warns_and_costs_only_time(cache_dir: Path) -> None:
    cache_dir.mkdir(parents=True)
    (cache_dir / "demo").write_text("a file where the folder should be")
    with pytest.warns(SSSWarning, match="demo cache could not be written"):
        written = cache.write_npz("demo", "key", {"values": np.zeros(2)})
    assert written.status == "off" and written.path is None and np.array_equal(written.arrays["values"], np.zeros(2))


@pytest.mark.parametrize("key", ["", "../escape", "a/b", "a.b"])
def test_keys_are_plain_names(cache_dir: Path, key: str) -> None:
    with pytest.raises(ValueError, match="cache key"):
        cache.read_npz("demo", key, required={})


def test_a_killed_writer_s_temporary_file_is_cleared_later_but_a_live_one_is_kept(cache_dir: Path) -> None:
    import os
    import time

    folder = cache_dir / "demo"
    folder.mkdir(parents=True)
    stale, live = folder / ".old.npz.abc.part.npz", folder / ".new.npz.def.part.npz"
    stale.write_bytes(b"half a file")
    live.write_bytes(b"being written")
    hours_ago = time.time() - 2 * cache.STALE_TEMPORARY_S
    os.utime(stale, (hours_ago, hours_ago))
    cache.write_npz("demo", "key", {"values": np.zeros(2)})
    assert not stale.exists() and live.exists()


def test_a_damaged_entry_in_the_way_is_replaced_by_the_writer_s_own(cache_dir: Path) -> None:
    folder = cache_dir / "demo"
    folder.mkdir(parents=True)
    (folder / "key.npz").write_bytes(b"")  # what a crash of an old version's writer left
    written = cache.write_npz("demo", "key", {"values": np.arange(3.0)})
    assert written.status == "stored"
    found = cache.read_npz("demo", "key", required={"values": 1})
    assert found.arrays is not None and np.array_equal(found.arrays["values"], np.arange(3.0))


def test_an_entry_of_other_arrays_is_not_taken_for_the_writer_s_own(cache_dir: Path) -> None:
    cache.write_npz("demo", "key", {"other": np.zeros(2)})
    written = cache.write_npz("demo", "key", {"values": np.arange(3.0)})  # the old one lacks "values": damaged
    assert written.status == "stored" and np.array_equal(written.arrays["values"], np.arange(3.0))


# Each writer process: announce itself, wait for the start signal, write the same key with its own arrays
# (sizes differ, so the writers finish at different times), and print what it went on with.
WRITER = """
import json, os, sys, time
import numpy as np
from sss_core import cache
index, folder = int(sys.argv[1]), sys.argv[2]
open(os.path.join(folder, f"ready-{index}"), "w").close()
while not os.path.exists(os.path.join(folder, "go")):
    time.sleep(0.001)
written = cache.write_npz("race", "key", {"writer": np.int64(index), "values": np.full(20_000 * (index + 1), float(index))})
print(json.dumps({"status": written.status, "writer": int(written.arrays["writer"]),
                  "values": float(written.arrays["values"].sum())}))
"""


def test_writers_started_together_all_use_the_first_complete_entry_and_it_is_never_replaced(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import json
    import os
    import subprocess
    import sys
    import time

    folder = tmp_path / "cache"
    environment = {**os.environ, cache.ENV_VAR: str(folder),
                   "PYTHONPATH": os.pathsep.join([str(Path(cache.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    count = 4
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(index), str(tmp_path)], env=environment,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for index in range(count)]
    try:
        while not all((tmp_path / f"ready-{index}").exists() for index in range(count)):
            assert all(writer.poll() is None for writer in writers), "a writer process ended before the start"
            time.sleep(0.01)
        (tmp_path / "go").touch()
        outputs = [writer.communicate(timeout=120) for writer in writers]
    finally:
        for writer in writers:
            if writer.poll() is None:
                writer.kill()
                writer.wait()
    assert all(writer.returncode == 0 for writer in writers), [err for _, err in outputs]
    results = [json.loads(out) for out, _ in outputs]
    assert sorted(result["status"] for result in results) == ["kept"] * (count - 1) + ["stored"]
    winner = next(result["writer"] for result in results if result["status"] == "stored")
    assert {(result["writer"], result["values"]) for result in results} == {(winner, 20_000.0 * (winner + 1) * winner)}
    entry = folder / "race" / "key.npz"
    before = entry.stat().st_ino, entry.read_bytes()
    monkeypatch.setenv(cache.ENV_VAR, str(folder))
    later = cache.write_npz("race", "key", {"writer": np.int64(99), "values": np.zeros(3)})
    assert later.status == "kept" and int(later.arrays["writer"]) == winner
    assert (entry.stat().st_ino, entry.read_bytes()) == before
    assert sorted(path.name for path in (folder / "race").iterdir()) == ["key.npz"]  # no temporary file left
