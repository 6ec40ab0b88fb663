"""Every repeatable option of the command line (found in its own parsers) refuses an item given
twice, naming the option and both items, before anything runs: a NAME=VALUE item by its name,
any other item itself."""
from __future__ import annotations

import argparse

import pytest

from snake_cli.main import COMMANDS, build_parser
from studies.options import AppendOnce, item_key


def repeatable_options():
    parser = build_parser(COMMANDS)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return [(name, action) for name, command in sub.choices.items() for action in command._actions
            if isinstance(action, argparse._AppendAction) or action.nargs in ("+", "*")]


def _item(action, value="1") -> str:
    if action.choices:
        return sorted(action.choices)[0]
    return f"plant.c_t={value}" if "=" in (action.metavar or "") or action.dest == "start_value" else "plant.w_x"


def test_the_matrix_sees_every_repeatable_option():
    found = {(name, action.option_strings[-1]) for name, action in repeatable_options()}
    assert {("run", "-v"), ("sweep", "--grid"), ("fit", "--sigma"), ("fit", "--param"),
            ("fit", "--column")} <= found


@pytest.mark.parametrize("name,action", repeatable_options(), ids=lambda x: getattr(x, "dest", x))
def test_every_repeatable_option_refuses_an_item_given_twice(name, action, capsys):
    assert isinstance(action, AppendOnce)
    option = action.option_strings[-1]
    first, second = _item(action, "1"), _item(action, "2")
    with pytest.raises(SystemExit) as done:
        build_parser([name]).parse_args([name, option, first, option, second])
    err = capsys.readouterr().err.strip()
    assert done.value.code == 2 and len(err.splitlines()) == 1
    assert f"{item_key(second)} is given twice" in err and option in err and repr(second) in err, err


@pytest.mark.parametrize("first,second,same", [("a.b=1", "a.b=2", True), ("a.b=1", "a.c=1", False),
                                               (("a.b", "1"), ("a.b", "3"), True), ("x", "x", True),
                                               ("x", "y", False), (" a.b =1", "a.b=2", True)])
def test_two_items_are_the_same_by_their_name(first, second, same):
    assert (item_key(first) == item_key(second)) is same
