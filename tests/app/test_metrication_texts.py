"""The metrication figures people read come from one source: sss_core.solver.graph's bounds and the measured value.

The 6-neighbour caption, Help and ``sss render --help`` once gave 73 %, 60.4 %, 12.8 % and 4.9 % with no word of
which was the worst case over directions and which a measurement. Every percentage they print now is either a bound
from :data:`sss_core.solver.graph.METRICATION_BOUNDS`, said to be the bound, or the value
:func:`sss_core.analysis.metrication.metrication_error` measured on the scene shown, said to be measured.
"""

from __future__ import annotations

import re

import pytest

from sss_core.solver.graph import NEIGHBOURHOODS, metrication_bound_text

PERCENT = re.compile(r"\d+(?:\.\d+)? %")
BOUNDS = {metrication_bound_text(n) for n in NEIGHBOURHOODS}


@pytest.mark.parametrize("neighbourhood", NEIGHBOURHOODS)
def test_each_stencil_presets_caption_gives_its_bound_as_the_bound(neighbourhood):
    from sss_core.scenes.presets import preset

    caption = preset(f"stencil-{neighbourhood}").caption
    assert PERCENT.findall(caption) == [metrication_bound_text(neighbourhood)]
    assert "worst direction, the bound" in caption


def test_the_measured_caption_says_which_figure_is_measured_and_which_the_bound():
    from sss_core.analysis.metrication import metrication_error
    from sss_core.pipeline import run_scene
    from sss_core.scenes.presets import preset, scene_caption

    sphere = preset("stencil-6")
    result = run_scene(sphere.settings_at(16))
    measured = metrication_error(result)
    caption = scene_caption(sphere, result)
    mean, largest = f"{100 * measured.mean:.1f} %", f"{100 * measured.max:.1f} %"
    assert f"Measured on this scene, on the 6-neighbour graph, D is on average {mean} and at most {largest}" in caption
    # The bound twice (the preset's words, the measure's comparison), the measure once each; nothing else.
    assert sorted(PERCENT.findall(caption)) == sorted(["73.2 %", "73.2 %", mean, largest])
    assert measured.max < 0.732  # on this sphere the measure stays below the bound the caption states


def test_help_gives_only_bounds_and_says_so():
    from app.qt.help import METHOD_HTML

    figures = PERCENT.findall(METHOD_HTML)
    assert figures == [metrication_bound_text(n) for n in (6, 26, 290)]
    assert "(the bound)" in METHOD_HTML and "measured" in METHOD_HTML


def test_sss_render_help_gives_every_stencils_bound_and_says_so(capsys):
    from sss_core.commands.cli import main

    assert main(["render", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help over lines
    assert PERCENT.findall(text) == [metrication_bound_text(n) for n in NEIGHBOURHOODS]
    assert "in its worst direction (the bound)" in text


def test_the_docs_say_which_figure_is_the_bound_and_which_is_measured():
    """The model page gives the bounds, from the one source; the benchmarks page gives both, each labelled."""
    from pathlib import Path

    docs = Path(__file__).resolve().parents[2] / "docs"
    model = (docs / "model.md").read_text()
    start = model.index("- Metrication:")
    paragraphs = model[start:model.index("\n- ", model.index("- Less metrication:") + 3)]
    assert set(PERCENT.findall(paragraphs)) == BOUNDS
    benchmarks = (docs / "benchmarks.md").read_text()
    section = benchmarks[benchmarks.index("## Metrication of the stencils"):benchmarks.index("## Sweeps")]
    assert "**bound**" in section and "**measured**" in section
    rows = [line.split("|")[1:-1] for line in section.splitlines() if re.match(r"\| \d+ \|", line)]
    assert [int(row[0]) for row in rows] == list(NEIGHBOURHOODS)
    for row in rows:
        assert row[3].strip().startswith(metrication_bound_text(int(row[0])))
