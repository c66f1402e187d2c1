"""Movies of an animation: ``.mp4`` (H.264), ``.gif``, or a folder of PNG frames.

``.mp4`` is encoded by ffmpeg (the binary that the ``imageio-ffmpeg`` package
ships) through imageio, with libx264 and the ``yuv420p`` pixel format that
every standard player decodes; that format needs an even width and height, so
an odd last row or column is dropped. ``.gif`` goes through imageio's Pillow
plugin, looping forever (Pillow merges identical consecutive frames into one
longer frame). An output that is a folder, or ends with ``/``, gets one
``frame_00000.png`` per frame.

Every file is written under a temporary name in its own folder and renamed
when it is complete, so a reader never sees half a movie and a failed run
leaves the previous file as it was.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

#: The highest frame rate of a movie, frames per second.
MAX_FPS = 240.0

MovieKind = Literal["mp4", "gif", "png"]
MOVIE_SUFFIXES: tuple[str, ...] = (".mp4", ".gif")
PNG_PATTERN = "frame_{:05d}.png"


def movie_kind(path: str | os.PathLike[str]) -> MovieKind:
    """What an output path asks for: ``mp4``, ``gif``, or ``png`` (a folder of frames).

    Examples
    --------
    >>> from sss_core.outputs.movie import movie_kind
    >>> movie_kind("twist.mp4"), movie_kind("twist.GIF"), movie_kind("frames/")
    ('mp4', 'gif', 'png')
    """
    text = os.fspath(path)
    if text.endswith(("/", os.sep)) or Path(text).is_dir():
        return "png"
    suffix = Path(text).suffix.lower()
    if suffix == ".mp4":
        return "mp4"
    if suffix == ".gif":
        return "gif"
    raise SSSInputError(
        f"The movie '{text}' has an extension this tool cannot encode; end it in .mp4 or .gif, or give a folder "
        "(ending in /) for PNG frames."
    )


def _writable_folder(folder: Path, target: str) -> Path:
    folder = folder if str(folder) else Path(".")
    if not folder.is_dir():
        raise SSSInputError(f"The folder '{folder}' does not exist; create it or choose another path for '{target}'.")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SSSInputError(f"The folder '{folder}' is not writable; choose another path for '{target}'.")
    return folder


def _temporary_path(folder: Path, stem: str, suffix: str) -> Path:
    # A fresh name, not a file made by mkstemp: the encoder creates it, so it gets the usual permissions
    # (mkstemp's are owner-only). The suffix stays last, since ffmpeg picks the container by it.
    return folder / f".{stem}.{uuid.uuid4().hex[:12]}.partial{suffix}"


class MovieWriter:
    """Write frames one at a time to a movie or a folder of PNGs, atomically.

    Use it as a context manager: the movie appears when the block ends
    without an error; on an error the partial file is removed.

    Parameters
    ----------
    path : path-like
        ``X.mp4``, ``X.gif``, or a folder (created when its parent exists).
    fps : float, default: 24.0
        Frames per second.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from sss_core.outputs.movie import MovieWriter
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "ramp.gif"
    >>> with MovieWriter(target, fps=10) as movie:
    ...     for level in range(3):
    ...         movie.append(np.full((16, 24, 3), 100 * level, dtype=np.uint8))
    >>> movie.frames_written, target.is_file()
    (3, True)
    """

    def __init__(self, path: str | os.PathLike[str], *, fps: float = 24.0) -> None:
        if not (np.isfinite(fps) and 0 < fps <= MAX_FPS):
            raise SSSInputError(f"The frame rate must be more than 0 and at most {MAX_FPS:g} frames per second; "
                                f"got {fps}.")
        self.kind: MovieKind = movie_kind(path)
        self.path = Path(path)
        self.fps = float(fps)
        self.frames_written = 0
        self._size: tuple[int, int] | None = None
        self._writer: Any = None
        self._temporary: Path | None = None
        if self.kind == "png":
            if not self.path.is_dir():
                _writable_folder(self.path.parent, str(self.path))
                self.path.mkdir()
            _writable_folder(self.path, str(self.path))
            return
        folder = _writable_folder(self.path.parent, str(self.path))
        self._temporary = _temporary_path(folder, self.path.stem, self.path.suffix.lower())

    def _open(self) -> None:
        assert self._temporary is not None
        if self.kind == "mp4":
            import imageio.v2 as imageio

            self._writer = imageio.get_writer(
                self._temporary, format="FFMPEG", mode="I", fps=self.fps, codec="libx264", pixelformat="yuv420p",
                quality=7, macro_block_size=2, ffmpeg_log_level="error", output_params=["-movflags", "+faststart"],
            )
        else:
            import imageio.v3 as iio

            self._writer = iio.imopen(self._temporary, "w", plugin="pillow", extension=".gif")

    def append(self, image: NDArray[np.uint8]) -> None:
        """Add one ``(height, width, 3)`` uint8 RGB frame; every frame has the first one's size."""
        frame = np.asarray(image)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"a movie frame must be an (height, width, 3) uint8 array; got {frame.dtype} {frame.shape}")
        if self.kind == "mp4":
            frame = frame[: frame.shape[0] // 2 * 2, : frame.shape[1] // 2 * 2]
        size = (int(frame.shape[0]), int(frame.shape[1]))
        if self._size is None:
            self._size = size
        elif size != self._size:
            raise ValueError(f"every movie frame must be {self._size[1]}x{self._size[0]}; got {size[1]}x{size[0]}")
        if self.kind == "png":
            self._write_png(frame)
        else:
            if self._writer is None:
                self._open()
            if self.kind == "mp4":
                self._writer.append_data(np.ascontiguousarray(frame))
            else:
                self._writer.write(frame, duration=1000.0 / self.fps, loop=0, is_batch=False)
        self.frames_written += 1

    def _write_png(self, frame: NDArray[np.uint8]) -> None:
        from PIL import Image

        from sss_core.atomic import write_with

        image = Image.fromarray(frame)
        write_with(self.path / PNG_PATTERN.format(self.frames_written), lambda temporary: image.save(temporary, format="PNG"))

    def close(self) -> Path:
        """Finish the movie and put it in place; returns its path (the folder, for PNG frames)."""
        if self.kind == "png":
            # Frames beyond this movie's last, left by a longer earlier run, would play after it.
            stale = self.frames_written
            while (self.path / PNG_PATTERN.format(stale)).is_file():
                (self.path / PNG_PATTERN.format(stale)).unlink()
                stale += 1
            return self.path
        assert self._temporary is not None
        if self.frames_written == 0:
            self.abort()
            raise SSSInputError(f"No frames were given, so the movie '{self.path}' was not written.")
        self._writer.close()
        self._writer = None
        try:
            os.replace(self._temporary, self.path)
        except OSError as error:
            self.abort()
            from sss_core.atomic import describe_os_error

            raise SSSInputError(describe_os_error(error, self.path)) from None
        self._temporary = None
        return self.path

    def abort(self) -> None:
        """Drop a movie that will not be finished, removing its temporary file."""
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # the encoder may already be broken; the file goes either way
                pass
            self._writer = None
        if self._temporary is not None:
            self._temporary.unlink(missing_ok=True)
            self._temporary = None

    def __enter__(self) -> MovieWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()


def write_movie(frames: Iterable[NDArray[np.uint8]], path: str | os.PathLike[str], *, fps: float = 24.0) -> Path:
    """Write frames (``(height, width, 3)`` uint8 each) to ``.mp4``, ``.gif`` or a folder of PNGs.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from sss_core.outputs.movie import write_movie
    >>> folder = str(pathlib.Path(tempfile.mkdtemp()) / "frames") + "/"  # a folder: PNG frames
    >>> images = [np.full((8, 8, 3), level, dtype=np.uint8) for level in (0, 255)]
    >>> sorted(p.name for p in write_movie(images, folder).iterdir())
    ['frame_00000.png', 'frame_00001.png']
    """
    with MovieWriter(path, fps=fps) as movie:
        for frame in frames:
            movie.append(frame)
    return movie.path
