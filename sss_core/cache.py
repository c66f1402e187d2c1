"""The one on-disk cache: tetrahedral meshes, path-traced images, anything slow to rebuild and keyed by its inputs.

Where
    ``$SSS_CACHE_DIR`` when that variable is set (tests point it at a
    temporary folder), else the user cache folder of the platform
    (``platformdirs.user_cache_path("sss-explorer")``: ``~/.cache/sss-explorer``
    on Linux). Each kind of entry has its own sub-folder (``tets``,
    ``path-traced``).
Keys
    :func:`cache_key` hashes everything that changes the result: arrays by
    dtype, shape and bytes; everything else by its JSON text with sorted keys.
    A format number or library version belongs in the key, so that a new
    format never reads an old entry.
Writes
    The first complete entry wins (:func:`sss_core.atomic.write_new`): a
    temporary file beside the entry, synced, then hard-linked under the
    entry's name only if no entry is there. Of several processes that build
    the same entry at once, the one that finishes first publishes it; the
    others keep it, and :func:`write_npz` hands them its arrays, so every
    process goes on with the same result (a slow computation that is not
    bitwise repeatable, such as a tetrahedral mesh on a platform where its
    seed cannot be fixed, still gives one answer per cache). An entry is
    never replaced; only a damaged one is removed, and then rebuilt. A
    reader never sees half a file. A writer killed mid-write leaves only its
    temporary file, which a later write removes once it is an hour old.
Damage
    An entry that cannot be read (empty, truncated, not a zip, wrong arrays or
    shapes, values the caller's check refuses) is removed and reported as
    ``"damaged"``: the caller rebuilds it. A cache that cannot be written
    costs time, never the result: :func:`write_npz` warns and goes on.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sss_core.atomic import write_new
from sss_core.errors import SSSInputError
from sss_core.warnings import SSSWarning

__all__ = ["ENV_VAR", "CacheRead", "CacheWrite", "cache_folder", "cache_key", "cache_root", "read_npz", "write_npz"]

#: Set it to a folder to keep the cache there (tests use a temporary one).
ENV_VAR = "SSS_CACHE_DIR"
APP_NAME = "sss-explorer"

Status = Literal["hit", "miss", "damaged"]
WriteStatus = Literal["stored", "kept", "off"]
Arrays = dict[str, NDArray[Any]]


def cache_root() -> Path:
    """The cache's top folder: ``$SSS_CACHE_DIR``, else the platform's user cache folder (not created here).

    Examples
    --------
    >>> import os
    >>> from sss_core.cache import cache_root
    >>> os.environ["SSS_CACHE_DIR"] = "/tmp/sss-cache-example"
    >>> str(cache_root())
    '/tmp/sss-cache-example'
    >>> del os.environ["SSS_CACHE_DIR"]
    """
    override = os.environ.get(ENV_VAR)
    if override:
        return Path(override).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_path(APP_NAME))


def cache_folder(kind: str) -> Path:
    """The folder of one kind of entry, e.g. ``cache_folder("tets")`` (not created here)."""
    if not kind or "/" in kind or kind.startswith("."):
        raise ValueError(f"A cache kind is a plain folder name; got {kind!r}")
    return cache_root() / kind


def _feed(digest: Any, part: object) -> None:
    if isinstance(part, np.ndarray):
        contiguous = np.ascontiguousarray(part)
        digest.update(f"array {contiguous.dtype.str} {contiguous.shape}".encode())
        digest.update(contiguous.tobytes())
    elif isinstance(part, bytes):
        digest.update(b"bytes")
        digest.update(part)
    else:
        digest.update(json.dumps(part, sort_keys=True, default=float).encode())
    digest.update(b"\0")


def cache_key(*parts: object) -> str:
    """A 32-hex-digit key from arrays, bytes and JSON-able values, in order.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.cache import cache_key
    >>> a = cache_key(np.zeros(3), {"spp": 4}, "format 1")
    >>> a == cache_key(np.zeros(3), {"spp": 4}, "format 1"), a == cache_key(np.zeros(3), {"spp": 8}, "format 1")
    (True, False)
    >>> len(a)
    32
    """
    digest = hashlib.sha256()
    for part in parts:
        _feed(digest, part)
    return digest.hexdigest()[:32]


def entry_path(kind: str, key: str) -> Path:
    """Where the entry ``key`` of ``kind`` is (or would be) stored."""
    if not key or not all(c.isalnum() or c in "-_" for c in key):
        raise ValueError(f"A cache key is letters, digits, '-' and '_'; got {key!r}")
    return cache_folder(kind) / f"{key}.npz"


@dataclass(frozen=True)
class CacheRead:
    """What :func:`read_npz` found.

    Parameters
    ----------
    status : {"hit", "miss", "damaged"}
        ``damaged``: an entry was there but unusable; it has been removed.
    path : Path
    arrays : dict, optional
        The stored arrays on a hit, else None.
    reason : str
        Why a damaged entry was refused ("" otherwise).
    """

    status: Status
    path: Path
    arrays: Arrays | None = None
    reason: str = ""


def read_npz(kind: str, key: str, *, required: Mapping[str, int | None],
             check: Callable[[Arrays], None] | None = None) -> CacheRead:
    """Read an entry, or say why not; a damaged one is removed so that the caller rebuilds it.

    Parameters
    ----------
    kind, key : str
    required : dict
        Array name to its number of dimensions (None: any), e.g. ``{"image": 3}``.
    check : callable, optional
        ``check(arrays)`` raises ``ValueError`` (or :class:`SSSInputError`) for
        values that do not make a valid entry (shapes that disagree, NaN).

    Examples
    --------
    >>> import tempfile, os
    >>> import numpy as np
    >>> from sss_core.cache import read_npz, write_npz
    >>> os.environ["SSS_CACHE_DIR"] = tempfile.mkdtemp()
    >>> _ = write_npz("demo", "k1", {"values": np.arange(3.0)})
    >>> read_npz("demo", "k1", required={"values": 1}).arrays["values"]
    array([0., 1., 2.])
    >>> _ = (read_npz("demo", "k1", required={}).path).write_bytes(b"")  # an empty file, as a killed write leaves
    >>> read_npz("demo", "k1", required={"values": 1}).status
    'damaged'
    >>> read_npz("demo", "k1", required={"values": 1}).status
    'miss'
    >>> del os.environ["SSS_CACHE_DIR"]
    """
    path = entry_path(kind, key)
    try:
        identity = path.stat().st_ino
    except OSError:
        return CacheRead("miss", path)
    try:
        with np.load(path, allow_pickle=False) as stored:
            names = set(getattr(stored, "files", ()))
            missing = sorted(set(required) - names)
            if missing:
                raise ValueError(f"it lacks {', '.join(missing)}")
            arrays = {name: np.array(stored[name]) for name in names}
        for name, ndim in required.items():
            if ndim is not None and arrays[name].ndim != ndim:
                raise ValueError(f"its {name} has {arrays[name].ndim} dimensions, not {ndim}")
        if check is not None:
            check(arrays)
    except Exception as error:  # any unreadable entry is rebuilt, never fatal
        # np.load raises EOFError on an empty file, BadZipFile on a truncated one, ValueError on text, OSError...
        reason = f"{type(error).__name__}: {error}"
        try:
            if path.stat().st_ino == identity:  # not a good entry another process has published meanwhile
                path.unlink()
        except OSError:
            pass  # another process removed it first
        return CacheRead("damaged", path, reason=reason)
    return CacheRead("hit", path, arrays)


#: A temporary file this old was left by a writer that was killed; a live writer renames its own within seconds.
STALE_TEMPORARY_S = 3600.0


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove the temporary files of writers killed mid-write (SIGKILL, power loss), never a live writer's."""
    now = time.time()
    for leftover in folder.glob(".*.part.npz"):
        try:
            if now - leftover.stat().st_mtime > STALE_TEMPORARY_S:
                leftover.unlink()
        except OSError:
            pass  # its writer renamed or removed it meanwhile


@dataclass(frozen=True)
class CacheWrite:
    """What :func:`write_npz` did, and the arrays the caller should go on with.

    Parameters
    ----------
    status : {"stored", "kept", "off"}
        ``stored``: the caller's arrays are the entry now. ``kept``: another
        writer's complete entry was there first and is kept; ``arrays`` are
        that entry's, so that every process uses the same result. ``off``:
        the cache could not be written (a warning says why); ``arrays`` are
        the caller's own.
    path : Path, optional
        The entry, or None when ``status`` is ``off``.
    arrays : dict
    """

    status: WriteStatus
    path: Path | None
    arrays: Arrays


def write_npz(kind: str, key: str, arrays: Mapping[str, ArrayLike], *, required: Mapping[str, int | None] | None = None,
              check: Callable[[Arrays], None] | None = None, compressed: bool = False) -> CacheWrite:
    """Store an entry unless a complete one is there already: the first writer wins, later ones use its arrays.

    Parameters
    ----------
    kind, key : str
    arrays : dict
        Array name to values.
    required, check : optional
        As for :func:`read_npz`, for the entry another writer left (default:
        the names and dimensions of ``arrays``). A damaged one is removed and
        this call's arrays are stored in its place.
    compressed : bool, default: False

    Returns
    -------
    CacheWrite
        Its ``arrays`` are what the caller should use from now on.

    Examples
    --------
    >>> import tempfile, os
    >>> import numpy as np
    >>> from sss_core.cache import write_npz
    >>> os.environ["SSS_CACHE_DIR"] = tempfile.mkdtemp()
    >>> write_npz("demo", "k2", {"values": np.arange(3.0)}).status
    'stored'
    >>> later = write_npz("demo", "k2", {"values": np.ones(3)})  # a second process with another result
    >>> later.status, later.arrays["values"]
    ('kept', array([0., 1., 2.]))
    >>> del os.environ["SSS_CACHE_DIR"]
    """
    path = entry_path(kind, key)
    own = {name: np.asarray(values) for name, values in arrays.items()}
    shapes = dict(required) if required is not None else {name: values.ndim for name, values in own.items()}

    def save(temporary: Path) -> None:
        with open(temporary, "wb") as stream:
            if compressed:
                np.savez_compressed(stream, **own)  # type: ignore[arg-type]
            else:
                np.savez(stream, **own)  # type: ignore[arg-type]

    for _ in range(3):  # a damaged entry found in the way is removed and this one stored in its place
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            _remove_stale_temporaries(path.parent)
            if write_new(path, save):
                return CacheWrite("stored", path, own)
        except (OSError, SSSInputError) as error:
            warnings.warn(f"The {kind} cache could not be written at '{path}' ({error}); set {ENV_VAR} to a writable "
                          "folder to reuse results.", SSSWarning, stacklevel=2)
            return CacheWrite("off", None, own)
        first = read_npz(kind, key, required=shapes, check=check)
        if first.arrays is not None:
            return CacheWrite("kept", first.path, first.arrays)
    warnings.warn(f"The {kind} cache entry '{path}' was found damaged again and again; this result is not cached.",
                  SSSWarning, stacklevel=2)
    return CacheWrite("off", None, own)
