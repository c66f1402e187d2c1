"""The algorithm step by step, for the classroom: small graphs, the method's rounds and Dijkstra's order.

:mod:`sss_core.teach.graphs` holds the six-node paper graph and the 2-D slice
of a scene's voxel graph; :mod:`sss_core.teach.rounds` runs the method's
round-by-round search and Dijkstra's order on them, recording every write;
:mod:`sss_core.commands.teach` is ``sss teach``.
"""

from __future__ import annotations

from sss_core.teach.graphs import AXES, CHANNELS, SliceInfo, TeachGraph, busiest_layer, paper_graph, slice_graph
from sss_core.teach.rounds import SearchStep, SearchTrace, dijkstra_order, relaxation_rounds

__all__ = [
    "AXES",
    "CHANNELS",
    "SearchStep",
    "SearchTrace",
    "SliceInfo",
    "TeachGraph",
    "busiest_layer",
    "dijkstra_order",
    "paper_graph",
    "relaxation_rounds",
    "slice_graph",
]
