"""The material text on the command line: parsed once at the edge, refused in one sentence, written back whole."""

from __future__ import annotations

import json

import pytest

from sss_core.commands.cli import main

from ..refusals import assert_one_sentence_refusal


@pytest.mark.parametrize(
    ("material", "message"),
    [
        ("layered:jelly", "Unknown material preset 'jelly' in 'layered:jelly'; the presets are apple"),  # unknown preset
        ("layered:", "needs two presets after 'layered:'"),  # empty part
        ("veined:marble+ketchup+cream", "needs two presets after 'veined:'"),  # too many parts
        ("veined,scale=big", "scale=big in 'veined,scale=big' must be a number"),  # bad number
        ("veined,scale=-3", "scale must be a positive length in mm, at most 1e6 (a km); got -3.0 (in "),  # negative
        ("marble,eta=0.5", "eta must be a number from 1 to 3; got 0.5 (in "),  # out of range
        ("marble,eta=nan", "eta=nan in 'marble,eta=nan' must be a finite number"),  # NaN
        ("striped:marble+ketchup", "Unknown material kind 'striped'"),  # unknown mode
    ],
)
def test_malformed_material_text_exits_2_with_one_sentence(material, message, capsys):
    code = main(["render", "--model", "sphere", "--resolution", "12", "--shadow-map", "64", "--material", material])
    assert code == 2
    err = capsys.readouterr().err
    assert message in assert_one_sentence_refusal(err, names="material", value=f"'{material}'")


def test_the_run_statistics_name_the_material_in_its_canonical_text(tmp_path):
    stats = tmp_path / "stats.json"
    code = main(["render", "--model", "sphere", "--resolution", "12", "--shadow-map", "64",
                 "--material", " Veined , seed=3", "--json", str(stats)])
    assert code == 0
    assert json.loads(stats.read_text())["material"] == "veined:marble+ketchup,seed=3"
