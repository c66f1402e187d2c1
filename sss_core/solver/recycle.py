"""Large result arrays handed out again once nothing holds them any more: fresh pages cost a light change dearly.

A numpy array of tens of megabytes comes from the operating system as new
pages, and touching them the first time (a page fault each 4 kB) cost about a
tenth of a solve at resolution 128 and a fifth of the spreading model's frame.
A :class:`Recycler` keeps the arrays of its last few results and gives a set
back when no result references it any more, with the tag it was last handed
out for, so that a caller knows what the arrays still hold, and what that
caller said it would write (``written``): on another grid of the same shape
only those voxels need their fill value again, not the whole array (at
resolution 128 the solver's 75 MB cost 10–35 ms to fill on every new shape).
"""

from __future__ import annotations

import sys
import threading
import weakref
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray


class Recycler:
    """A few sets of arrays, each handed out again when nobody else holds any of them.

    Parameters
    ----------
    keep : int
        How many sets to keep (a window holds the result shown and the one
        being computed, so 3 leaves one to spare).
    max_entries : int
        Sets larger than this many elements in all are neither kept nor
        recycled, so a large grid keeps no spare copy.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.recycle import Recycler
    >>> recycler, grid = Recycler(keep=2, max_entries=10_000), np.zeros(3)
    >>> (first,), ready, _ = recycler.take([((4, 5), np.float64)], tag=grid, written=np.array([3, 7]))
    >>> ready  # new memory: what it holds is unknown
    False
    >>> del first  # the result that held it is gone
    >>> (again,), ready, _ = recycler.take([((4, 5), np.float64)], tag=grid)
    >>> ready  # the same memory, last handed out for the same grid
    True
    >>> del again
    >>> (other,), ready, written = recycler.take([((4, 5), np.float64)], tag=np.zeros(3))
    >>> ready, written  # another grid: what the last user wrote (it said none)
    (False, None)
    """

    def __init__(self, *, keep: int, max_entries: int) -> None:
        self._keep = keep
        self._max_entries = max_entries
        self._sets: list[list[Any]] = []
        self._lock = threading.Lock()

    def take(self, specs: list[tuple[tuple[int, ...], DTypeLike]], *, tag: object,
             written: NDArray[np.int64] | None = None) -> tuple[list[NDArray[Any]], bool, NDArray[np.int64] | None]:
        """Arrays of the given ``(shape, dtype)``s, whether they were last handed out for ``tag`` (by identity), and
        the ``written`` of their last use.

        Arrays that are not ready hold anything, unless their last user gave
        ``written`` (the flat indices it would write, the rest left as they
        were); that comes back, None for fresh memory or a user who gave none.
        ``tag`` is kept by a weak reference, so it must be an object that
        supports one (an array); ``written`` is kept as it is.
        """
        wanted = [(tuple(shape), np.dtype(dtype)) for shape, dtype in specs]
        if sum(int(np.prod(shape)) for shape, _ in wanted) > self._max_entries:
            return [np.empty(shape, dtype=dtype) for shape, dtype in wanted], False, None
        with self._lock:
            for i, entry in enumerate(self._sets):
                arrays = entry[0]
                if [(a.shape, a.dtype) for a in arrays] == wanted and all(_unreferenced(a) for a in arrays):
                    self._sets.append(self._sets.pop(i))
                    ready = entry[1]() is tag
                    last_written = entry[2]
                    entry[1], entry[2] = weakref.ref(tag), written
                    return list(arrays), ready, last_written
            fresh = [np.empty(shape, dtype=dtype) for shape, dtype in wanted]
            self._sets.append([tuple(fresh), weakref.ref(tag), written])
            del self._sets[:-self._keep]
            return fresh, False, None


def _unreferenced(array: NDArray[Any]) -> bool:
    """Nothing but the recycler holds ``array`` (nor any view of it: a view holds its base)."""
    # References: the recycler's tuple, the caller's loop name, this argument and getrefcount's own.
    return sys.getrefcount(array) == 4
