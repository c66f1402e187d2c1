"""The ``sss`` command explains itself: "did you mean" for a misspelt name, help on every option, refusals first."""

from __future__ import annotations

import argparse
import re

import pytest

from sss_core.commands.cli import build_parser, main

from ..refusals import assert_one_sentence_refusal


@pytest.mark.parametrize(("args", "says"), [
    (["render", "--resolutoin", "32"], "Unknown option '--resolutoin'; did you mean '--resolution'? (see 'sss render --help')."),
    (["render", "--lite-dir=1,0,0"], "did you mean '--light-dir'?"),
    (["rendr"], "invalid choice: 'rendr'; did you mean 'render'?"),
    (["render", "--coefficients", "transprt"], "invalid choice: 'transprt'; did you mean 'transport'?"),
    (["render", "--model", "bunyy"], "Unknown model 'bunyy'; did you mean 'bunny'? (use one of bunny, sphere,"),
    (["render", "--material", "marbel"], "Unknown material preset 'marbel'; did you mean 'marble'? (the presets are"),
    (["render", "--material", "veined:marble+ketchp"], "Unknown material preset 'ketchp' in 'veined:marble+ketchp'; "
                                                       "did you mean 'ketchup'?"),
    (["render", "--material", "veind:marble+ketchup"], "did you mean 'veined'? (use layered or veined)"),
    (["render", "--preset", "stencil-25"], "There is no scene preset 'stencil-25'; did you mean 'stencil-26'?"),
    (["animate", "--model", "sphere", "--deform", "twst"], "Unknown deformer 'twst'; did you mean 'twist'?"),
    (["compare", "--model", "sphere", "--method", "dipol"],
     "Unknown comparison method 'dipol'; did you mean 'dipole'? (the known ones are dijkstra,"),
    (["compare", "--model", "sphere", "--reference", "path-traced,"], "Unknown comparison method 'path-traced,'; "
                                                                      "did you mean 'path-traced'?"),
    (["compare", "--suite", "quik", "--out", "{tmp}/s"], "There is no suite called 'quik'; did you mean 'quick'?"),
    (["compare", "--suite", "quick", "--out", "{tmp}/s", "--method", "dipol"], "is not one of them; did you mean "
                                                                             "'dipole'?"),
])
def test_a_misspelt_name_is_refused_with_what_it_may_have_meant_before_any_work(args, says, tmp_path, capsys):
    assert main([arg.replace("{tmp}", str(tmp_path)) for arg in args]) == 2
    err = capsys.readouterr().err
    assert says in err
    # One sentence on one line: no progress line before the refusal (sss compare printed one for --method dipol),
    # no traceback; it echoes the misspelt name.
    misspelt = re.search(r"'([^']+)'", says).group(1)
    assert_one_sentence_refusal(err, value=misspelt)
    assert err.startswith("sss: ")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["render", "--model", "teapot"], ["render", "--material", "jade"],
                                  ["compare", "--method", "nope"], ["render", "--foo"]])
def test_a_name_close_to_nothing_gets_no_guess(args, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "did you mean" not in err
    assert_one_sentence_refusal(err, value=args[-1])


def test_an_unknown_model_in_compare_is_refused_before_the_progress_line(capsys):
    assert main(["compare", "--model", "no_such_model", "--resolution", "12", "--method", "dijkstra"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sss: Unknown model 'no_such_model'")
    assert_one_sentence_refusal(err, names="model", value="no_such_model")


def _commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    found = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, command in action.choices.items():
                found[f"{parser.prog} {name}"] = command
                found.update({f"{parser.prog} {name} {k}": v for k, v in _commands(command).items()})
    return found


def test_every_option_of_every_command_has_help():
    from app.__main__ import build_parser as explorer_parser

    parsers = {"sss": build_parser(), **_commands(build_parser()), "sss-explorer": explorer_parser()}
    silent = [f"{name} {'/'.join(action.option_strings) or action.dest}" for name, parser in parsers.items()
              for action in parser._actions
              if not isinstance(action, argparse._SubParsersAction)  # its commands are checked one by one below
              and action.help != argparse.SUPPRESS and not (action.help or "").strip()]
    silent += [f"{name} {choice.dest}" for name, parser in parsers.items() for action in parser._actions
               if isinstance(action, argparse._SubParsersAction) for choice in action._choices_actions
               if not (choice.help or "").strip()]
    assert silent == []
    assert len(parsers) >= 7  # sss, its six commands, sss-explorer


def test_the_radiance_models_help_describes_the_summed_spreading(capsys):
    assert main(["render", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "every seed's light summed with diffusion's profile" in text
    assert "lateral spreading" not in text  # the old single-path description
