"""What the status bar says about the result on screen: a short line a person reads, and the details behind it.

The line says how often the view is updating (while the light moves), what the
last update recomputed, in words, and its size, and, while the light is dragged,
when the image is a coarser preview (:func:`preview_words`); the tooltip holds the
figures (each stage's milliseconds, the draw time, the solver) for whoever
wants them.

Examples
--------
>>> from app.render.status_line import ran_words
>>> ran_words(["shadow", "seeds", "solve", "shade"])
'relit: shadow map, seeds, paths, shading'
>>> ran_words(["grid", "material", "kappa", "medium", "shadow", "seeds", "solve", "shade"])
'new scene'
>>> ran_words([])
'nothing to recompute'
>>> preview_words(64, 128)
'Preview at R=64 while dragging (R=128 when the drag ends)'
"""

from __future__ import annotations

from collections.abc import Iterable

from sss_core.result import SceneResult

#: Each pipeline stage in a word or two.
STAGE_NAMES = {
    "mesh": "mesh", "grid": "voxels", "material": "material", "kappa": "attenuation", "medium": "graph",
    "shadow": "shadow map", "seeds": "seeds", "solve": "paths", "shade": "shading", "spreading": "spreading",
}
#: The stages a light change reruns: an update that ran only these relit the scene.
LIGHT_STAGES = frozenset({"shadow", "seeds", "solve", "shade", "spreading"})


def ran_words(stages: Iterable[str]) -> str:
    """What an update recomputed, in words."""
    ran = [name for name in stages if name != "total"]
    if not ran:
        return "nothing to recompute"
    if "mesh" in ran or "grid" in ran:
        return "new scene"  # everything after the grid runs again: naming each stage says nothing more
    kind = "relit" if set(ran) <= LIGHT_STAGES else "updated"
    return f"{kind}: " + ", ".join(STAGE_NAMES.get(name, name) for name in ran)


def preview_words(shown: int, requested: int) -> str:
    """What the status line says first when the image is a coarser preview of the resolution asked for."""
    return f"Preview at R={shown} while dragging (R={requested} when the drag ends)"


def status_summary(result: SceneResult, rate: float, *, preview_of: int | None = None) -> str:
    """The status bar's line for a result: the update rate (while it moves), what ran and in how long, the size.

    ``preview_of``: the resolution asked for when ``result`` is a coarser preview of it (the line starts by
    saying so).
    """
    ran = [name for name in result.timings_ms if name != "total"]
    total = float(result.timings_ms.get("total", 0.0))
    speed = f"{rate:.1f} images/s" if rate > 0 else "Ready"
    shape = "×".join(map(str, result.grid.shape))
    preview = "" if preview_of is None else preview_words(result.settings.resolution, preview_of) + " · "
    return (f"{preview}{speed} · {ran_words(ran)}, {total:.0f} ms · {shape} grid, {result.grid.n_occupied:,} voxels, "
            f"{len(result.seeds):,} seeds")


def status_details(result: SceneResult, draw_ms: float) -> str:
    """The figures behind the line (its tooltip): each stage's time, the draw, the solver."""
    stages = "\n".join(f"  {STAGE_NAMES.get(name, name)} ({name}): {ms:.1f} ms"
                       for name, ms in result.timings_ms.items() if name != "total") or "  (all cached)"
    return (f"Last update, per stage:\n{stages}\ncompute {result.timings_ms.get('total', 0.0):.0f} ms, "
            f"draw {draw_ms:.0f} ms\nsolver: {result.paths.algorithm}")
