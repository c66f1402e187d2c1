"""The refusal helper of the tests refuses what a refusal test must not let through."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from ..refusals import assert_one_sentence_refusal

GOOD = "sss: Argument --resolution: must be a whole number from 8 to 512 voxels along the longest side; got '4'; " \
       "see 'sss render --help'.\n"


def test_a_good_refusal_passes_and_gives_its_sentence():
    text = assert_one_sentence_refusal(GOOD, names="--resolution", value="4")
    assert text.startswith("Argument --resolution") and text.endswith("--help'.")


def test_numbers_file_names_and_abbreviations_are_not_sentence_ends():
    assert_one_sentence_refusal("sss: --out names 'x.jpg', which should end in .png; got 12.5 e.g. for a.\n",
                                names=("--out",), value="12.5")


def test_an_empty_value_must_be_shown_quoted():
    assert_one_sentence_refusal("sss: Argument --size-mm: '' is not a number.\n", names="--size-mm", value="")
    with pytest.raises(AssertionError, match="echo"):
        assert_one_sentence_refusal("sss: Argument --size-mm: a number is needed.\n", names="--size-mm", value="")


@pytest.mark.parametrize(
    ("message", "names", "value", "complaint"),
    [
        ("Traceback (most recent call last):\n  File \"x\", line 1\nValueError: --resolution 4\n", "--resolution", "4",
         "traceback"),
        ("sss: --resolution must be from 8 to 512. Got 4 instead.\n", "--resolution", "4", "more than one sentence"),
        ("sss: --resolution must be from 8 to 512;\ngot 4.\n", "--resolution", "4", "more than one line"),
        ("sss: --resolution must be a whole number from 8 to 512.\n", "--resolution", "4", "does not echo"),
        ("sss: The resolution must be from 8 to 512; got 4.\n", "--resolution", "4", "does not name"),
        ("sss: Argument --size-mm: got 'abc'\n", "--size-mm", "abc", "does not end"),
        ("RuntimeWarning: overflow\nsss: --zoom must be finite; got 1e300.\n", "--zoom", "1e300", "warning"),
        ("sss: \n", (), None, "empty"),
        ("sss: --amplitude needs --deform; got 2.\n", ("--amplitude", "--speed"), "2", "does not name '--speed'"),
    ],
)
def test_a_refusal_that_says_less_than_one_clear_sentence_is_rejected(message, names, value, complaint):
    with pytest.raises(AssertionError, match=complaint):
        assert_one_sentence_refusal(message, names=names, value=value)


#: Tests that expect exit code 2 without a sentence of ours to check, and why.
NOT_OUR_SENTENCE = {
    # app.screenshots is the maintainers' tool for the README's pictures; its usage errors are argparse's own.
    "tests/app/test_startup.py::test_the_screenshot_script_has_a_real_command_line",
}
HELPERS = {"assert_one_sentence_refusal", "one_sentence"}


def _expects_exit_2(node: ast.AST) -> bool:
    """``main(...) == 2``, ``x.returncode == 2``, ``stopped.value.code == 2``, ``code == EXIT_BAD_INPUT`` ..."""
    if not isinstance(node, ast.Compare) or not any(isinstance(op, ast.Eq) for op in node.ops):
        return False
    right, left = node.comparators[0], node.left
    if not ((isinstance(right, ast.Constant) and right.value == 2)
            or (isinstance(right, ast.Name) and right.id == "EXIT_BAD_INPUT")):
        return False
    return ((isinstance(left, ast.Call) and isinstance(left.func, ast.Name) and left.func.id == "main")
            or (isinstance(left, ast.Attribute) and left.attr in ("returncode", "code"))
            or (isinstance(left, ast.Name) and left.id == "code"))


def refusal_tests_without_the_helper(root: Path) -> list[str]:
    """Test functions under ``root`` that expect exit code 2 but never reach the refusal helper.

    A function reaches it by calling it, or by calling a function of its module that does (``_refused``,
    ``refused``, ``one_line_error``).
    """
    missing = []
    for path in sorted(root.rglob("test_*.py")):
        tree = ast.parse(path.read_text())
        functions = {node.name: node for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
        calls = {name: {call.func.id for call in ast.walk(node)
                        if isinstance(call, ast.Call) and isinstance(call.func, ast.Name)}
                 for name, node in functions.items()}
        reaching = {name for name, called in calls.items() if called & HELPERS}
        while grown := {name for name, called in calls.items() if name not in reaching and called & reaching}:
            reaching |= grown
        missing += [f"{path.relative_to(root.parent).as_posix()}::{name}" for name, node in functions.items()
                    if name.startswith("test_") and name not in reaching
                    and any(_expects_exit_2(inner) for inner in ast.walk(node))]
    return missing


def test_every_test_of_a_refusal_checks_its_sentence_with_the_helper():
    """A test that expects exit code 2 checks the sentence too: one sentence, what it names, the value."""
    tests = Path(__file__).resolve().parents[1]
    assert sorted(set(refusal_tests_without_the_helper(tests)) - NOT_OUR_SENTENCE) == []


def test_the_scan_finds_a_refusal_test_that_does_not_check_its_sentence(tmp_path):
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_some.py").write_text(
        "def _refused(argv):\n    assert main(argv) == 2\n    return one_sentence(err)\n\n"
        "def test_checked():\n    _refused(['render'])\n\n"
        "def test_only_the_code():\n    assert main(['render', '--resolution', '0']) == 2\n\n"
        "def test_a_process():\n    out = run()\n    assert out.returncode == 2 and 'must' in out.stderr\n")
    assert refusal_tests_without_the_helper(tmp_path / "tests") == [
        "tests/test_some.py::test_only_the_code", "tests/test_some.py::test_a_process"]
