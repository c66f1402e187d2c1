"""``sss teach``: the search step by step on the paper graph or a slice of a scene, as a table or as JSON.

This module does not import :mod:`sss_core.commands.cli`; the ``sss`` command adds the
scene options and passes the function that reads them, as for ``sss compare``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from sss_core.errors import SSSInputError
from sss_core.teach.graphs import AXES, CHANNELS, TeachGraph, paper_graph, scene_slice_graph
from sss_core.teach.rounds import SearchTrace, dijkstra_order, number, relaxation_rounds

if TYPE_CHECKING:
    from sss_core.settings import SceneSettings

#: The resolution of ``sss teach --graph slice`` when none is given: a slice small enough to read its values.
TEACH_RESOLUTION = 20
#: The scene options that most often go with the wrong graph, and their values for a slice when not given. None
#: tells "not given" from the default, so that the paper graph, which has no scene, can refuse them.
SCENE_DEFAULTS = {"model": "bunny", "resolution": TEACH_RESOLUTION, "material": "marble"}


def add_teach_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss teach`` beyond the scene ones (which ``sss_core.commands.cli`` adds)."""
    group = parser.add_argument_group("lesson")
    group.add_argument("--graph", choices=("paper", "slice"), default="paper",
                       help="paper: the six-node graph A-F (default); slice: one layer of the scene's voxel graph")
    group.add_argument("--axis", choices=AXES, default=None, help="the slice is a layer across this axis (default z)")
    group.add_argument("--index", type=int, default=None,
                       help="the layer across --axis (default: of the middle layers, the one with the most seeds)")
    group.add_argument("--channel", choices=CHANNELS, default=None, help="whose κ gives the slice's costs (default red)")
    group.add_argument("--json", action="store_true", help="print the rounds, the path and the counts as JSON")
    parser.set_defaults(**dict.fromkeys(SCENE_DEFAULTS))
    temperature = parser._option_string_actions.get("--temperature")
    if temperature is not None:  # given, the lesson adds the soft model's values and edge uses at T
        temperature.help = ("also show each node's soft value D_T and each edge's expected use by the paths to the "
                            "lesson's node at this T (0 to 100; 0: the best path only)")
        parser.set_defaults(temperature=None)
    resolution = parser._option_string_actions.get("--resolution")
    if resolution is not None:  # the scene options' help gives the window's default
        resolution.help = f"voxels along the longest side (8-512, default {TEACH_RESOLUTION} here: a slice to read)"


def lesson_graph(args: argparse.Namespace, settings_from_args: Callable[[argparse.Namespace], SceneSettings]
                 ) -> TeachGraph:
    """The graph the options name; for a slice, the scene is computed first."""
    if args.graph == "paper":
        for names, what in ((("axis", "index", "channel"), "the slice"), (tuple(SCENE_DEFAULTS), "the scene")):
            given = [f"--{name}" for name in names if getattr(args, name) is not None]
            if given:
                one = len(given) == 1
                raise SSSInputError(f"{' and '.join(given)} choose{'s' if one else ''} {what} of --graph slice; the "
                                    f"paper graph has none, so leave {'it' if one else 'them'} out or give "
                                    f"--graph slice.")
        return paper_graph()
    from sss_core.pipeline import run_scene

    for name, value in SCENE_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if getattr(args, "temperature", None) is None:
        args.temperature = 0.0  # the scene's own model; the lesson's temperature is the soft part's

    result = run_scene(settings_from_args(args))
    channel = CHANNELS.index(args.channel) if args.channel is not None else 0
    try:
        return scene_slice_graph(result, axis=args.axis or "z", index=args.index, channel=channel)
    except SSSInputError as error:
        if args.index is None:
            raise
        # The core speaks of "the slice index"; on the command line that is the option the user typed.
        message = str(error)
        raise SSSInputError(f"Argument --index: {message[0].lower()}{message[1:]}") from None


def lesson_node(graph: TeachGraph, rounds: SearchTrace) -> int:
    """The node whose path the lesson shows: the paper graph's E; in a slice, the voxel the light reaches last."""
    if graph.target is not None:
        return graph.target
    values = rounds.final_values
    return int(np.argmax(np.where(np.isfinite(values), values, -np.inf)))


def _plain(values: np.ndarray) -> list[float | None]:
    """JSON has no inf: None where nothing is written."""
    return [float(v) if math.isfinite(v) else None for v in values.tolist()]


def lesson_json(graph: TeachGraph, rounds: SearchTrace, dijkstra: SearchTrace) -> dict[str, Any]:
    """The lesson as plain JSON values: the rounds, the path to the lesson's node, and both searches' counts.

    Examples
    --------
    >>> from sss_core.teach import dijkstra_order, paper_graph, relaxation_rounds
    >>> from sss_core.commands.teach import lesson_json
    >>> graph = paper_graph()
    >>> lesson = lesson_json(graph, relaxation_rounds(graph), dijkstra_order(graph))
    >>> lesson["path"], lesson["rounds"][1], lesson["writes"]
    (['A', 'B', 'D', 'C', 'E'], [0.0, 2.0, 6.0, None, 9.0, None], {'rounds': 11, 'dijkstra': 9})
    """
    node = lesson_node(graph, rounds)
    path = rounds.path_to_seed(node)[::-1]  # from the seed to the node, as the light goes
    lesson: dict[str, Any] = {
        "graph": graph.kind,
        "nodes": list(graph.names),
        "edges": [[graph.names[a], graph.names[b], float(c)]
                  for a, b, c in zip(graph.edge_from.tolist(), graph.edge_to.tolist(), graph.edge_cost.tolist(),
                                     strict=True)],
        "seeds": {graph.names[n]: float(v) for n, v in zip(graph.seed_nodes.tolist(), graph.seed_values.tolist(),
                                                            strict=True)},
        "rounds": [_plain(rounds.values_after(k)) for k in range(len(rounds))],
        "written": [[graph.names[n] for n in step.written.tolist()] for step in rounds.steps],
        "sentences": [step.sentence for step in rounds.steps],
        "values": _plain(rounds.final_values),
        "path": [graph.names[n] for n in path],
        "path_value": _plain(rounds.final_values[[node]])[0],
        "writes": {"rounds": rounds.writes, "dijkstra": dijkstra.writes},
        "relaxations": {"rounds": rounds.relaxations, "dijkstra": dijkstra.relaxations},
        "expansions": {"rounds": rounds.expansions, "dijkstra": dijkstra.expansions},
        "dijkstra": {
            "order": [graph.names[n] for n in dijkstra.settle_order],
            "steps": len(dijkstra) - 1,
            "writes": dijkstra.writes,
            "relaxations": dijkstra.relaxations,
            "sentences": [step.sentence for step in dijkstra.steps],
        },
    }
    if graph.slice is not None:
        where = graph.slice
        coords = where.voxel_coords
        lesson["path"] = [coords[n].tolist() for n in path]
        lesson["path_voxels"] = [int(where.voxel_index[n]) for n in path]
        lesson["slice"] = {"axis": AXES[where.axis], "index": where.index, "channel": CHANNELS[where.channel],
                           "grid_shape": list(where.grid_shape), "plane_shape": list(where.plane_shape),
                           "voxel_size_mm": where.voxel_size, "neighbourhood": where.neighbourhood,
                           "voxels": coords.tolist(), "voxel_index": where.voxel_index.tolist()}
    return lesson


def lesson_table(graph: TeachGraph, rounds: SearchTrace, dijkstra: SearchTrace) -> str:
    """The lesson as text: the values after each round (the paper graph) or the final values as a grid (a slice).

    Then each step's sentence, both searches' counts and the path to the lesson's node.

    Examples
    --------
    >>> from sss_core.teach import dijkstra_order, paper_graph, relaxation_rounds
    >>> from sss_core.commands.teach import lesson_table
    >>> graph = paper_graph()
    >>> table = lesson_table(graph, relaxation_rounds(graph), dijkstra_order(graph)).splitlines()
    >>> print(table[1]); print(table[3]); print(table[-1])
    round     A    B    C    D    E    F  writes
        1     0    2    6    ∞    9    ∞       3
    Shortest path to E: A → B → D → C → E (value 6).
    """
    lines = []
    node = lesson_node(graph, rounds)
    if graph.slice is None:
        lines.append(f"The paper graph: {graph.n_nodes} nodes, {graph.n_edges} edges, seed "
                     f"{', '.join(f'{graph.names[n]} = {number(v)}' for n, v in zip(graph.seed_nodes, graph.seed_values, strict=True))}.")
        lines.append("round " + "".join(f"{name:>5}" for name in graph.names) + "  writes")
        for k, step in enumerate(rounds.steps):
            lines.append(f"{k:>5} " + "".join(f"{number(v):>5}" for v in rounds.values_after(k)) + f"  {step.writes:>6}")
    else:
        where = graph.slice
        lines.append(f"Layer {where.index} across {AXES[where.axis]} of the scene's voxel graph ({CHANNELS[where.channel]} "
                     f"κ, h = {where.voxel_size:.3g} mm, {where.neighbourhood} neighbours): {graph.n_nodes} voxels, "
                     f"{graph.n_edges} edges, {len(graph.seed_nodes)} seeds.")
        lines.append(f"Final optical depth per voxel ({AXES[[a for a in range(3) if a != where.axis][0]]} down, "
                     f"{AXES[[a for a in range(3) if a != where.axis][1]]} across; . outside the object):")
        picture = np.full(where.plane_shape, "     .", dtype=object)
        for n, value in enumerate(rounds.final_values.tolist()):
            row, col = (int(c) for c in graph.positions[n])
            picture[row, col] = f"{number(value):>6}"
        low = graph.positions.min(axis=0).astype(int)
        high = graph.positions.max(axis=0).astype(int) + 1
        lines.extend("".join(row) for row in picture[low[0]:high[0], low[1]:high[1]])
    lines.append("")
    lines.extend(step.sentence for step in rounds.steps)
    lines.append("")
    lines.extend(step.sentence for step in dijkstra.steps[: 8 if graph.slice is not None else None])
    if graph.slice is not None and len(dijkstra) > 8:
        lines.append(f"… {len(dijkstra) - 8} more steps, one per voxel.")
    path = rounds.path_to_seed(node)[::-1]
    lines.append("")
    lines.append(f"The rounds: {rounds.writes} writes, {rounds.expansions} values sent on, {rounds.relaxations} edges "
                 f"looked at. Dijkstra's order: {dijkstra.writes} writes, {dijkstra.expansions} values sent on, "
                 f"{dijkstra.relaxations} edges looked at.")
    lines.append(f"Shortest path to {graph.names[node]}: {' → '.join(graph.names[n] for n in path)} "
                 f"(value {number(rounds.final_values[node])}).")
    return "\n".join(lines)


def run_teach(args: argparse.Namespace, *,
              settings_from_args: Callable[[argparse.Namespace], SceneSettings]) -> int:
    """``sss teach``: print the lesson as a table, or with ``--json`` as one JSON object."""
    temperature = getattr(args, "temperature", None)
    graph = lesson_graph(args, settings_from_args)
    rounds, dijkstra = relaxation_rounds(graph), dijkstra_order(graph)
    soft = None
    if temperature is not None:
        from sss_core.teach.soft import soft_lesson

        soft = soft_lesson(graph, lesson_node(graph, rounds), temperature=temperature)
    if args.json:
        lesson = lesson_json(graph, rounds, dijkstra)
        if soft is not None:
            from sss_core.teach.soft import soft_json

            lesson["soft"] = soft_json(graph, soft)
        print(json.dumps(lesson))
    else:
        text = lesson_table(graph, rounds, dijkstra)
        if soft is not None:
            from sss_core.teach.soft import soft_table

            text += "\n\n" + "\n".join(soft_table(graph, soft))
        print(text)
    return 0
