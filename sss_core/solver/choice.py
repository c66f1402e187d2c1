"""Which exact algorithm solves a medium, and why: every rule of the choice in one function.

:func:`choose_algorithm` takes what the rules read (the lightest and
heaviest edge per channel, the occupied voxels, the threads) and returns a
:class:`Choice`: the algorithm's name, how the parallel one shares the
threads, and the reason in words, which the result keeps
(:attr:`~sss_core.solver.paths.OpticalPaths.reason`). The rules, in order:

1. ``algorithm=`` other than ``"auto"`` is taken as asked for (the reason
   says so), or refused in one sentence when it cannot run on this medium.
2. ``heap`` when a channel has no bucket width (its lightest edge is 0: some
   κ is 0) or its edges span :data:`MAX_BUCKETS` buckets or more, and on a
   grid with no occupied voxel.
3. ``parallel`` when every channel's ring of buckets is at most
   :data:`~sss_core.solver.buckets.MAX_RING_BUCKETS` long (a κ contrast below
   about 145 with 26 neighbours: every homogeneous medium, and the veined and
   layered mixes of the presets); else ``buckets``.
4. How ``parallel`` shares W threads among C channels: the first C - C % W
   run whole, one per thread; each of the C % W left over is cut into W
   slabs, unless there is one thread or fewer than :data:`SPLIT_MIN_VOXELS`
   occupied voxels (then every channel runs whole: a cut's phases would cost
   more than they save).
5. A cut that does not settle within
   :data:`~sss_core.solver.buckets.MAX_PHASES` phases (light crossing it back
   and forth, which no real shape has shown) is solved again in one slab:
   :func:`after_unsettled_split`. It cannot be foreseen, so it is the one rule
   applied during a solve; the result's reason records it.

The backend (numba or GPU) is chosen before any of this, by
:func:`sss_core.backends.stages_for`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.solver import buckets
from sss_core.solver.buckets import MAX_RING_BUCKETS

Algorithm = Literal["auto", "parallel", "buckets", "heap"]
#: The names :func:`choose_algorithm` may choose.
ALGORITHMS = ("parallel", "buckets", "heap")
#: Beyond this many circular buckets the heap is used instead.
MAX_BUCKETS = 1 << 22
#: Below this many occupied voxels every channel runs whole: splitting one costs more than it saves.
SPLIT_MIN_VOXELS = 150_000


@dataclass(frozen=True)
class EdgeRange:
    """What the rules read of a medium: its edges' range per channel and its size.

    Parameters
    ----------
    lightest, heaviest : numpy.ndarray
        ``(C,)`` the lightest edge h · min|o| · min κ and the heaviest
        h · max|o| · max κ per channel, over the occupied voxels (inf and
        -inf where none is occupied).
    n_occupied : int
        Occupied voxels.
    neighbourhood : int
        The stencil, named in refusals.
    shortest_over_longest : float
        The stencil's shortest over its longest offset, for the refusal's
        contrast figure.
    """

    lightest: NDArray[np.float64]
    heaviest: NDArray[np.float64]
    n_occupied: int
    neighbourhood: int
    shortest_over_longest: float

    @property
    def n_channels(self) -> int:
        """Channels C."""
        return int(self.lightest.shape[0])


@dataclass(frozen=True)
class Choice:
    """The algorithm chosen for a medium, how it shares the threads, and why.

    Parameters
    ----------
    name : {"parallel", "buckets", "heap"}
        The algorithm (:mod:`sss_core.solver.paths`).
    reason : str
        Why, in words: "asked for" when ``algorithm=`` named it.
    deltas, n_buckets : numpy.ndarray
        ``(C,)`` bucket width and ring length per channel (0 for the heap).
    n_workers : int
        Threads the choice was made for.
    split_channels : int
        ``parallel`` only: how many of the last channels are cut into
        ``n_slabs`` slabs; the others run whole.
    n_slabs : int
        Slabs per split channel (``n_workers``, or 1 after
        :func:`after_unsettled_split`).
    """

    name: str
    reason: str
    deltas: NDArray[np.float64]
    n_buckets: NDArray[np.int64]
    n_workers: int
    split_channels: int = 0
    n_slabs: int = 1


def bucket_ring(edges: EdgeRange) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """Bucket width just below the lightest edge, the ring's length (a power of two), and where that fits.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.choice import EdgeRange, bucket_ring
    >>> edges = EdgeRange(np.array([1.0, 0.0]), np.array([1.8, 1.0]), 10, 26, 1.0)
    >>> deltas, n_buckets, fits = bucket_ring(edges)
    >>> n_buckets.tolist(), fits.tolist()
    ([4, 0], [True, False])
    """
    lightest, heaviest = edges.lightest, edges.heaviest
    n_channels = edges.n_channels
    finite = np.isfinite(lightest) & np.isfinite(heaviest)
    spans = np.divide(heaviest, lightest, out=np.full(n_channels, np.inf), where=finite & (lightest > 0))
    fits = finite & (lightest > 0) & (spans + 3 < MAX_BUCKETS)
    deltas = np.where(fits, lightest * (1.0 - 1e-9), 0.0)
    ring = np.floor(np.divide(heaviest, deltas, out=np.zeros(n_channels), where=fits)) + 3
    n_buckets = np.where(fits, 2 ** np.ceil(np.log2(np.where(fits, ring, 1.0))), 0).astype(np.int64)
    return deltas, n_buckets, fits


def choose_algorithm(edges: EdgeRange, *, n_workers: int, requested: Algorithm = "auto") -> Choice:
    """The one selection point: which algorithm solves a medium with these edges on ``n_workers`` threads, and why.

    Parameters
    ----------
    edges : EdgeRange
        What the rules read of the medium.
    n_workers : int
        Solver threads (:func:`~sss_core.solver.threads.default_workers`).
    requested : {"auto", "parallel", "buckets", "heap"}, default: "auto"
        ``"auto"`` applies the rules of the module doc; another name is
        taken as asked for, or refused in one sentence when it cannot run.

    Returns
    -------
    Choice

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.choice import EdgeRange, choose_algorithm
    >>> homogeneous = EdgeRange(np.full(3, 0.1), np.full(3, 0.1 * 3 ** 0.5), 200_000, 26, 3 ** -0.5)
    >>> choice = choose_algorithm(homogeneous, n_workers=2)
    >>> choice.name, choice.split_channels, choice.n_slabs
    ('parallel', 1, 2)
    >>> print(choice.reason)
    every channel's ring fits 4 buckets (at most 256): 2 channels whole, one per thread, and 1 cut into 2 slabs
    >>> print(choose_algorithm(homogeneous, n_workers=2, requested="heap").reason)
    asked for
    """
    if requested not in ("auto", *ALGORITHMS):
        raise SSSInputError(f"Unknown solver algorithm '{requested}'; use auto, parallel, buckets or heap.")
    n_channels = edges.n_channels
    none = np.zeros(n_channels), np.zeros(n_channels, dtype=np.int64)
    asked = requested != "auto"
    if requested == "heap":
        return Choice("heap", "asked for", *none, n_workers)
    if not (np.isfinite(edges.lightest).all() and edges.n_occupied > 0):
        return Choice("heap", ("asked for " + requested + ", but " if asked else "") + "no voxel is occupied",
                      *none, n_workers)
    deltas, n_buckets, fits = bucket_ring(edges)
    if not fits.all():
        if asked:
            raise SSSInputError("The bucket solvers need every κ > 0 and a moderate κ contrast; use 'heap'.")
        why = "some κ is 0, so no bucket width fits" if np.any(edges.lightest <= 0) else \
            f"the edge weights span more than {MAX_BUCKETS} buckets"
        return Choice("heap", why, *none, n_workers)
    longest_ring = int(n_buckets.max())
    short_ring = longest_ring <= MAX_RING_BUCKETS
    if requested == "buckets" or (not asked and not short_ring):
        reason = "asked for" if asked else \
            f"the κ contrast needs a ring of {longest_ring} buckets, more than the parallel solver's {MAX_RING_BUCKETS}"
        return Choice("buckets", reason, deltas, n_buckets, n_workers)
    if not short_ring:
        raise SSSInputError(
            f"The parallel solver needs a κ contrast within each channel below about "
            f"{(MAX_RING_BUCKETS - 3) * edges.shortest_over_longest:.2f} with {edges.neighbourhood} neighbours; "
            f"this medium needs {longest_ring} buckets, so use 'buckets'."
        )
    split = n_channels % n_workers if n_workers > 1 and edges.n_occupied >= SPLIT_MIN_VOXELS else 0
    whole = n_channels - split
    if n_workers == 1:
        schedule = "every channel whole on one thread"
    elif split == 0:
        small = f" (fewer than {SPLIT_MIN_VOXELS} occupied voxels to cut)" if n_channels % n_workers else ""
        schedule = f"every channel whole, one per thread{small}"
    else:
        cut = f"{split} channel{'s' if split != 1 else ''} cut into {n_workers} slabs"
        schedule = cut if whole == 0 else \
            f"{whole} channel{'s' if whole != 1 else ''} whole, one per thread, and {cut.replace(' channels', '').replace(' channel', '')}"
    reason = "asked for" if asked else \
        f"every channel's ring fits {longest_ring} buckets (at most {MAX_RING_BUCKETS})"
    return Choice("parallel", f"{reason}: {schedule}", deltas, n_buckets, n_workers, split, n_workers if split else 1)


def after_unsettled_split(choice: Choice) -> Choice:
    """Rule 5: the choice once a cut did not settle within the phase limit: one slab, on one thread.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.choice import EdgeRange, after_unsettled_split, choose_algorithm
    >>> choice = choose_algorithm(EdgeRange(np.full(3, 0.1), np.full(3, 0.2), 200_000, 26, 0.5), n_workers=2)
    >>> again = after_unsettled_split(choice)
    >>> again.n_slabs, again.n_workers, again.reason.endswith(f"did not settle within {120} phases, so solved again in one slab")
    (1, 1, True)
    """
    return replace(choice, reason=f"{choice.reason}; the cut did not settle within {buckets.MAX_PHASES} phases, so solved "
                                  "again in one slab", split_channels=choice.deltas.shape[0], n_slabs=1, n_workers=1)
