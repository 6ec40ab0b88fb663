"""The same text means the same number in every input: each numeric option of every command
(found in the command line's own parsers), ``-v``, a sweep's grid and variants file, a fit's
record, ``--param`` and ``--sigma``. A text outside the numbers' grammar is refused in each,
naming where it was given; a negative number is a value, never taken for an option."""
from __future__ import annotations

import argparse

import pytest

from cosim import values
from fmu_framework.numbers import read_number, read_whole_number, whole_number_option
from snake_cli.main import COMMANDS, build_parser
from studies.fit import FitError, parse_parameters, parse_sigmas, read_record
from studies.options import finite_number, positive_int, positive_number
from studies.sweep.spec import parse_grid, read_variants_file

from ..fmu_framework.test_numbers import BEYOND_THE_GRAMMAR, NO_NUMBER, PADDED

#: the option types that read a number, and the numbers they take
NUMBER_TYPES = {positive_int: read_whole_number, positive_number: read_number, finite_number: read_number,
                whole_number_option: read_whole_number}
BAD = BEYOND_THE_GRAMMAR + NO_NUMBER


def _commands():
    parser = build_parser(COMMANDS)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def numeric_options():
    """(command, option, type) of every option of every command whose type reads a number."""
    return [(name, action.option_strings[-1], action.type) for name, command in _commands().items()
            for action in command._actions if action.option_strings and action.type in NUMBER_TYPES]


def test_the_matrix_sees_the_numeric_options_of_every_command_that_has_one():
    found = {(c, o) for c, o, _ in numeric_options()}
    assert {("run", "--stop"), ("run", "--start"), ("sweep", "--workers"), ("fit", "--max-evaluations"),
            ("build", "--n-links"), ("report", "--frames")} <= found and len(found) >= 15


def test_no_option_reads_a_number_by_another_rule():
    """An option's type is a number type of the grammar, or no number at all (a path, a name,
    a choice, or a text its command parses by the grammar: -v, --grid, --param, --sigma)."""
    readers = {float, int, complex}
    found = [(name, a.option_strings[-1]) for name, command in _commands().items()
             for a in command._actions if a.type in readers]
    assert found == []


@pytest.mark.parametrize("command,option,kind", numeric_options(), ids=lambda x: getattr(x, "__name__", x))
@pytest.mark.parametrize("text", BAD)
def test_a_text_outside_the_grammar_is_refused_naming_the_option(command, option, kind, text, capsys):
    with pytest.raises(SystemExit) as done:
        build_parser([command]).parse_args([command, f"{option}={text}"])
    err = capsys.readouterr().err.strip()
    assert done.value.code == 2 and len(err.splitlines()) == 1
    assert f"argument {option}" in err and repr(text)[1:-1] in err, err


@pytest.mark.parametrize("command,option,kind", numeric_options(), ids=lambda x: getattr(x, "__name__", x))
@pytest.mark.parametrize("text", ["-1e-3", "-.5", "-2", "-inf", "-1E+2"])
def test_a_negative_number_is_read_as_the_options_value(command, option, kind, text, capsys):
    """It is refused for its domain (``> 0``, naming the option) or taken as the value; never
    taken for an option ('expected one argument')."""
    try:
        args = build_parser([command]).parse_args([command, option, text])
    except SystemExit:
        args = None
    err = capsys.readouterr().err
    assert "expected one argument" not in err, err
    try:
        value = kind(text)
    except (argparse.ArgumentTypeError, ValueError):
        assert f"argument {option}" in err, err
        return
    assert args is None or value in vars(args).values()
    assert value == NUMBER_TYPES[kind](text), err
    assert args is not None or "the following arguments are required" in err, err


@pytest.mark.parametrize("command,option,kind", numeric_options(), ids=lambda x: getattr(x, "__name__", x))
@pytest.mark.parametrize("text", PADDED)
def test_blanks_around_an_options_number_are_dropped(command, option, kind, text):
    assert kind(text) == kind(text.strip())


@pytest.mark.parametrize("text", BAD)
def test_minus_v_refuses_a_text_outside_the_grammar_naming_the_variable(text):
    with pytest.raises(ValueError, match=r"^plant\.m\[1\]=.* is not a real number$"):
        values.as_real("plant.m[1]", text)


@pytest.mark.parametrize("text", [t for t in BAD if "," not in t and ":" not in t and t.strip()])
def test_a_grid_refuses_a_text_outside_the_grammar(text):
    for spec in (f"plant.m={text},1.0", f"plant.m=0.1:{text}:3", f"plant.m=0.1:1:{text}"):
        with pytest.raises(ValueError, match=r"values must be numbers"):
            parse_grid(spec)


@pytest.mark.parametrize("text", [t for t in BAD if t.strip() and "," not in t])
def test_a_sweep_file_cell_outside_the_grammar_is_refused_naming_line_and_column(tmp_path, text):
    path = tmp_path / "v.csv"
    path.write_text(f"plant.m[1],plant.m[2]\n1.0,2.0\n1.5,{text}\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"v\.csv, line 3, column 2 \(plant\.m\[2\]\): .* is not a number"):
        read_variants_file(path)


@pytest.mark.parametrize("text", [t for t in BAD if "," not in t])
def test_a_fit_record_cell_outside_the_grammar_is_refused_naming_line_and_column(tmp_path, text):
    path = tmp_path / "r.csv"
    path.write_text(f"time,plant.w_x\n0.0,0.0\n\n0.1,{text}\n", encoding="utf-8")
    said = "the cell is empty" if not text.strip() else "is not a number"
    with pytest.raises(FitError, match=rf"r\.csv, line 4, column 2 \(plant\.w_x\): .*{said}"):
        read_record(path, None, 1.0)


@pytest.mark.parametrize("text", [t for t in BAD if ":" not in t])
def test_fit_param_and_sigma_refuse_a_text_outside_the_grammar(text):
    with pytest.raises(FitError, match="each a number"):
        parse_parameters(None, None, [f"plant.c_t=0.01:{text}"])
    with pytest.raises(FitError, match=r"--sigma 'plant\.w_x=.*': .*is not a number"):
        parse_sigmas([f"plant.w_x={text}"])


@pytest.mark.parametrize("text,said", [("-1", "a noise must be a finite number > 0"),
                                       ("0", "a noise must be a finite number > 0"),
                                       ("nan", "is not a finite number"), ("inf", "is not a finite number")])
def test_a_sigma_outside_its_domain_is_refused_before_any_run(text, said):
    with pytest.raises(FitError, match=said):
        parse_sigmas([f"plant.w_x={text}"])


def test_a_sigma_given_twice_is_refused_naming_both_values():
    with pytest.raises(FitError, match=r"--sigma plant\.w_x is given twice \(0\.01 and 0\.02\)"):
        parse_sigmas(["plant.w_x=0.01", "plant.w_x=0.02"])
