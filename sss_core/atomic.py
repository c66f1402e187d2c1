"""Every file the project writes goes through here: a temporary file beside the target, then a rename.

A failed or interrupted write (a full disk, no permission, an exception in
the middle, a killed process) leaves the old file as it was and no
half-written file under the target's name. The temporary file sits in the
target's own folder so that the rename never crosses file systems, and it
keeps the target's suffix so that writers which choose a format by the name
(VTK, Pillow, imageio) still do.

Two ways to publish the finished temporary file: :func:`atomic_path` (and
the writers built on it) renames it over any file already there, so the last
writer wins; :func:`write_new` hard-links it under the target's name only if
no file is there yet, so the first complete file wins and later writers keep
it (what a shared cache needs: processes that build the same entry at once
all end up using one).

Failures of the operating system become one sentence (:class:`SSSInputError`)
naming the file and what went wrong.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from sss_core.errors import SSSInputError

__all__ = ["atomic_path", "atomic_open", "write_bytes", "write_text", "write_with", "write_new", "describe_os_error"]


def describe_os_error(error: OSError, target: Path | str) -> str:
    """One sentence for an operating-system failure while writing ``target``."""
    name = str(target)
    if error.errno == errno.ENOSPC:
        return f"The disk is full; '{name}' was not written and any earlier file there is unchanged."
    if error.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"There is no permission to write '{name}'; choose another folder."
    if error.errno == errno.ENOENT:
        return f"The folder of '{name}' does not exist; create it or choose another path."
    if error.errno == errno.EISDIR:
        return f"'{name}' is a folder; give a file name."
    reason = error.strerror or type(error).__name__
    return f"Could not write '{name}': {reason[0].lower() + reason[1:]}."


def _target(path: str | os.PathLike[str]) -> Path:
    target = Path(path)
    if target.is_dir():
        raise SSSInputError(f"'{target}' is a folder; give a file name.")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise SSSInputError(f"The folder '{folder}' does not exist; create it or choose another path for '{target.name}'.")
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, allow_empty: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit it is renamed onto ``path``.

    For writers that want a file name (``mesh.save(tmp)``, ``image.save(tmp)``).
    The temporary path ends in the target's suffix. On any exception the
    temporary file is removed and the exception goes on (an ``OSError`` as an
    :class:`SSSInputError` sentence). With ``allow_empty=False`` an empty or
    missing temporary file (a writer that failed without raising, as VTK's
    may) is refused and the old file kept.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sss_core.atomic import atomic_path
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("hello")
    >>> target.read_text()
    'hello'
    """
    target = _target(path)
    with _temporary_beside(target) as temporary:
        yield temporary
        _check_written(temporary, target, allow_empty=allow_empty)
        os.replace(temporary, target)


@contextlib.contextmanager
def _temporary_beside(target: Path) -> Iterator[Path]:
    """A new empty temporary file in ``target``'s folder, removed on the way out whatever happens.

    An ``OSError`` in the block (the caller's writer, the final rename or link)
    becomes one :class:`SSSInputError` sentence naming ``target``.
    """
    try:
        handle, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".part{target.suffix}", dir=target.parent)
    except OSError as error:
        raise SSSInputError(describe_os_error(error, target)) from None
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
    except OSError as error:
        raise SSSInputError(describe_os_error(error, target)) from None
    finally:
        with contextlib.suppress(OSError):
            temporary.unlink()


def _check_written(temporary: Path, target: Path, *, allow_empty: bool) -> None:
    """Refuse a missing or (unless allowed) empty temporary file; give it the mode the target should have."""
    if not temporary.exists() or (not allow_empty and temporary.stat().st_size == 0):
        # A writer that failed quietly (VTK reports errors to its own log) left nothing usable.
        raise SSSInputError(f"Nothing was written to '{target}'; any earlier file there is unchanged.")
    _keep_mode(temporary, target)


def _keep_mode(temporary: Path, target: Path) -> None:
    """A new file gets the usual mode (umask applied), not mkstemp's 0600; an existing one keeps its mode."""
    try:
        mode = target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(temporary, mode)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", *, encoding: str | None = "utf-8") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; renamed onto ``path`` when the block ends cleanly.

    ``mode`` is ``"w"`` (text) or ``"wb"`` (bytes). The data are flushed and
    synced to disk before the rename.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sss_core.atomic import atomic_open
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "b.json"
    >>> with atomic_open(target) as stream:
    ...     _ = stream.write("{}")
    >>> target.read_text()
    '{}'
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes only ('w' or 'wb'); got {mode!r}")
    with atomic_path(path) as temporary:
        try:
            with open(temporary, mode, encoding=None if "b" in mode else encoding) as stream:
                yield stream
                stream.flush()
                os.fsync(stream.fileno())
        except OSError as error:
            raise SSSInputError(describe_os_error(error, Path(path))) from None


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as stream:
        stream.write(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "w", encoding=encoding) as stream:
        stream.write(text)
    return Path(path)


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> Path:
    """Call ``writer(temporary_path)`` and rename the result onto ``path``; returns the path.

    The writer must leave a non-empty file; one that leaves nothing is refused
    with a sentence and the old file is kept.
    """
    with atomic_path(path, allow_empty=False) as temporary:
        writer(temporary)
    return Path(path)


#: errno values of a file system that cannot make hard links (FAT, some network shares).
_NO_HARD_LINKS = frozenset(
    code for code in (getattr(errno, name, None) for name in ("EPERM", "ENOTSUP", "EOPNOTSUPP", "EMLINK", "ENOSYS"))
    if code is not None
)


def write_new(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> bool:
    """Write ``path`` only if no file is there: the first complete file wins, later writers keep it.

    ``writer(temporary_path)`` writes a temporary file beside ``path``; it is
    synced to disk and then hard-linked under the target's name, which the
    operating system does atomically and only when the name is free. Of
    several processes writing the same path at once, the one whose file is
    complete first publishes it; the others' files are discarded, and a file
    already there is never replaced. On a file system without hard links a
    rename is used after a check that the name is free, so two writers
    finishing in the same instant may both publish (the later one wins);
    readers still never see half a file.

    Returns
    -------
    bool
        True when this call's file is now at ``path``; False when a file was
        already there (this call's file is discarded).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sss_core.atomic import write_new
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "entry.txt"
    >>> write_new(target, lambda path: path.write_text("first"))
    True
    >>> write_new(target, lambda path: path.write_text("second"))
    False
    >>> target.read_text()
    'first'
    """
    target = _target(path)
    with _temporary_beside(target) as temporary:
        writer(temporary)
        _check_written(temporary, target, allow_empty=False)
        _sync(temporary)  # a published file is whole on disk, even after a power loss
        try:
            os.link(temporary, target)
        except FileExistsError:
            return False
        except OSError as error:
            if error.errno not in _NO_HARD_LINKS:
                raise
            if target.exists():
                return False
            os.replace(temporary, target)
    return True


def _sync(path: Path) -> None:
    descriptor = os.open(path, os.O_RDWR)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)
