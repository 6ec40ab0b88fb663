"""#31 class 10: what the help strings claim, checked against what the commands accept (the
sets of each archive read from the archive itself)."""
from __future__ import annotations

import argparse
import re

import pytest

from cosim.system import as_system
from snake_cli.main import COMMANDS, build_parser, main
from studies import cross_tool
from studies.sweep.cli import _execute as sweep_execute  # noqa: F401  (the command the help is of)

#: runs of whole archives and sweeps: the slow tier (make test; not make test-fast)
pytestmark = pytest.mark.slow


def _help(command) -> dict:
    """{option: help text} of a command's parser."""
    parser = build_parser([command])
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    return {opt: a.help or "" for a in sub._actions for opt in a.option_strings}


@pytest.fixture(scope="module")
def archives(built):
    return [as_system(built["ssp"]), as_system(built["path_following_ssp"])]


def test_the_set_listing_the_run_help_names_lists_every_archives_sets(archives, capsys):
    assert "cross-tool ARCHIVE --list-sets" in _help("run")["--set"]
    for system in archives:
        assert main(["cross-tool", str(system.path), "--list-sets"]) == 0
        assert capsys.readouterr().out.split() == system.parameter_set_names


def test_cross_tool_defaults_to_sets_the_archive_has(archives):
    for system in archives:
        sets = cross_tool.default_sets(system)
        assert sets and set(sets) <= set(system.parameter_set_names)
    assert cross_tool.default_sets(archives[0]) == cross_tool.SETS


def test_sweep_help_says_a_files_stop_time_wins_and_it_does(built, tmp_path):
    """--stop applies to a variant that does not set its own: a file's stop_time wins."""
    assert "a file's stop_time" in _help("sweep")["--stop"]
    (tmp_path / "v.csv").write_text("v_ref,stop_time\n0.1,0.3\n0.2,\n")
    assert main(["sweep", str(built["ssp"]), "--file", str(tmp_path / "v.csv"), "--stop", "0.1",
                 "--out", str(tmp_path / "sw"), "--workers", "1", "--no-progress"]) == 0
    rows = (tmp_path / "sw" / "summary.csv").read_text().splitlines()
    header = rows[0].split(",")
    stops = sorted(float(r.split(",")[header.index("stop_time")]) for r in rows[1:])
    assert stops == [0.1, 0.3]


def test_every_command_has_help_and_the_ssp_option_says_what_it_builds():
    for command in COMMANDS:
        helps = _help(command)
        assert all(text for opt, text in helps.items() if opt not in ("-h", "--help")), command
        if "--ssp" in helps:
            assert "alone is built" in helps["--ssp"] and "refused" in helps["--ssp"]


def test_an_output_option_names_the_formats_it_takes():
    helps = _help("run")
    assert ".csv" in helps["--out"] and ".npz" in helps["--out"] and "'-'" in helps["--out"]
    assert ".svg" in helps["--plot"] and "extension" in helps["--plot"]


def test_cross_tool_differences_are_to_the_master_with_a_scale_near_zero(built):
    """straight_gait ends near w_y = 0: the master's own row differs by 0, and the Jacobi
    master's position difference stays below 3 % of the motion (docs/running.md), not the
    hundreds of per cent a difference over |w_y| ~ 0 would give."""
    from snake_system.runners import RUNNERS
    rows = cross_tool.compare(built["ssp"], ("straight_gait",), [RUNNERS["master-jacobi"], RUNNERS["master"]])
    jacobi, master = rows
    assert master["d_pos"] == 0.0 and master["d_v"] == 0.0
    assert 0.0 < jacobi["d_pos"] < 0.03 and jacobi["d_v"] < 0.01


def _literal(token: str, default) -> bool:
    try:
        return float(token) == float(default)
    except (TypeError, ValueError):
        return token == str(default)


def test_every_default_a_help_string_states_is_the_default_the_command_takes():
    """Every "(default X)" of every option of every command: X is argparse's default for it
    (a value the command takes where X is a value; where the default is computed - None in
    argparse - the help describes it in words, e.g. "the number of cores", or as a template,
    "build/sweeps/<name>")."""
    checked = 0
    for command in COMMANDS:
        parser = build_parser([command])
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
        for action in sub._actions:
            for match in re.finditer(r"default:? ([^)\s;,]+)", action.help or ""):
                token = match.group(1)
                if action.default is None:     # computed: words, or a template of what it computes
                    assert "<" in token or not re.fullmatch(r"[0-9.e+-]+|.*/.*", token), (command, action.dest, token)
                else:
                    assert _literal(token, action.default), (command, action.dest, token, action.default)
                    checked += 1
    assert checked >= 20
