"""The refusal helper of the tests refuses what a refusal test must not let through."""

from __future__ import annotations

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
