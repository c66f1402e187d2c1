"""The atomic-write guarantee: a failed write leaves the old file intact and no stray temporary file."""

from __future__ import annotations

import errno
import os

import pytest

from sss_core.atomic import atomic_open, atomic_path, describe_os_error, write_new, write_text, write_with
from sss_core.errors import SSSInputError


def test_a_failing_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "session.json"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(target) as stream:
        stream.write("half of the new")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["session.json"]


def test_a_full_disk_is_one_sentence_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "figure.png"
    target.write_bytes(b"old")

    def writer(path):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(SSSInputError, match="disk is full"):
        write_with(target, writer)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["figure.png"]


def test_a_writer_that_leaves_nothing_is_refused(tmp_path):
    target = tmp_path / "fields.vti"
    target.write_bytes(b"old")
    with pytest.raises(SSSInputError, match="Nothing was written"):
        write_with(target, lambda path: None)
    assert target.read_bytes() == b"old"


def test_the_temporary_file_keeps_the_suffix_and_the_new_file_the_usual_mode(tmp_path):
    target = tmp_path / "surface.vtp"
    with atomic_path(target) as temporary:
        assert temporary.parent == tmp_path and temporary.suffix == ".vtp"
        temporary.write_text("x")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_missing_folder_or_a_folder_as_target_is_one_sentence(tmp_path):
    with pytest.raises(SSSInputError, match="does not exist"):
        write_text(tmp_path / "nowhere" / "a.json", "{}")
    with pytest.raises(SSSInputError, match="is a folder"):
        write_text(tmp_path, "{}")


def test_os_errors_become_sentences():
    assert "permission" in describe_os_error(OSError(errno.EACCES, "Permission denied"), "a.json")
    assert describe_os_error(OSError(errno.EIO, "Input/output error"), "a.json").endswith("input/output error.")


def test_write_new_keeps_the_first_file_and_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "entry.npz"
    assert write_new(target, lambda path: path.write_bytes(b"first"))
    first_inode = target.stat().st_ino
    assert not write_new(target, lambda path: path.write_bytes(b"second"))
    assert target.read_bytes() == b"first" and target.stat().st_ino == first_inode
    assert os.listdir(tmp_path) == ["entry.npz"]


def test_write_new_refuses_a_writer_that_leaves_nothing_and_publishes_nothing(tmp_path):
    target = tmp_path / "entry.npz"
    with pytest.raises(SSSInputError, match="Nothing was written"):
        write_new(target, lambda path: None)
    assert os.listdir(tmp_path) == []


def test_write_new_without_hard_links_still_keeps_an_existing_file(tmp_path, monkeypatch):
    def no_links(source, destination):
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)  # as on a FAT or some network file systems
    target = tmp_path / "entry.npz"
    assert write_new(target, lambda path: path.write_bytes(b"first"))
    assert not write_new(target, lambda path: path.write_bytes(b"second"))
    assert target.read_bytes() == b"first" and os.listdir(tmp_path) == ["entry.npz"]
