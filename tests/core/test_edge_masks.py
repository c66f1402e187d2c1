"""The bucket kernels' branch-free edge tests (sss_core.solver.edge_masks) against the tests made one edge at a time."""

import numpy as np
import pytest

from sss_core.solver.crossing import Edges
from sss_core.solver.edge_masks import CHUNK, full_chunk, improving_edges, lowest_bit
from sss_core.solver.graph import linear_offsets, stencil


def test_lowest_bit_finds_every_position_and_the_set_bits_in_order():
    for b in range(64):
        assert int(lowest_bit(np.uint64(1) << np.uint64(b))) == b
    rng = np.random.default_rng(3)
    for _ in range(50):
        bits = sorted(rng.choice(64, size=int(rng.integers(1, 20)), replace=False).tolist())
        mask = np.uint64(sum(1 << b for b in bits))
        found = []
        while mask:
            found.append(int(lowest_bit(mask)))
            mask &= mask - np.uint64(1)
        assert found == bits


@pytest.mark.parametrize("neighbourhood", [6, 18, 26, 98, 290])
@pytest.mark.parametrize("heterogeneous", [False, True])
def test_the_mask_holds_exactly_the_edges_that_lower_their_far_end(neighbourhood, heterogeneous):
    rng = np.random.default_rng(neighbourhood)
    shape = (9, 9, 9)
    offsets = stencil(neighbourhood)
    steps = linear_offsets(shape, offsets)
    lengths = 0.1 * np.linalg.norm(offsets, axis=1)
    weights = 2.0 * lengths
    kappa = rng.uniform(0.5, 4.0, size=int(np.prod(shape))) if heterogeneous else None
    edges = Edges(steps, lengths, weights, np.zeros(len(steps) + 1, np.int64), np.zeros(0, np.uint8))
    dist = rng.uniform(0.0, 2.0, size=int(np.prod(shape)))
    dist[rng.random(dist.shape) < 0.2] = np.inf  # not reached yet
    dist[rng.random(dist.shape) < 0.1] = -np.inf  # the empty shell
    p = np.ravel_multi_index((4, 4, 4), shape)
    d = float(dist[p]) if np.isfinite(dist[p]) else 0.7
    kp = 0.0 if kappa is None else float(kappa[p])
    for first in range(0, len(steps), CHUNK):
        stop = min(first + CHUNK, len(steps))
        mask = int(improving_edges(np.int64(p), d, kp, first, stop, dist, kappa, edges))
        for k in range(first, stop):
            q = p + steps[k]
            nd = d + (weights[k] if kappa is None else lengths[k] * (kp + kappa[q]) * 0.5)
            assert bool(mask >> (k - first) & 1) == bool(nd < dist[q]), k
        assert int(full_chunk(first, stop)) == (1 << (stop - first)) - 1
