"""System ids as a host takes them on its command line."""

import argparse

import pytest

from fsw.core.cli_args import sysid_list


@pytest.mark.parametrize("text,ids", [("3", [3]), ("1-4", [1, 2, 3, 4]), ("1-4,9,12-13", [1, 2, 3, 4, 9, 12, 13]),
                                      ("199", [199]), (" 5 , 7-8", [5, 7, 8])])
def test_ranges_and_lists(text, ids):
    assert sysid_list(text) == ids


@pytest.mark.parametrize("text,problem", [("0", "outside 1..199"), ("1-200", "outside 1..199"), ("5-3", "backwards"),
                                          ("1-4,3", "given twice"), ("a", "not an integer"), ("1,,2", "not an integer"),
                                          ("", "not an integer")])
def test_bad_lists_say_what_is_wrong(text, problem):
    with pytest.raises(argparse.ArgumentTypeError, match=problem):
        sysid_list(text)
