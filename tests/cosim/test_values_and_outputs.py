"""cosim.values (one rule for a value given to a variable) and cosim.outputs (where results
go), property by property, without a build: the rule for the whole class of inputs, drawn by
Hypothesis, each refusal naming the variable and the value."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cosim import outputs, values


@dataclass
class Var:
    type: str
    min: object = None
    max: object = None


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(finite)
def test_a_real_is_any_float_and_its_text(x):
    assert values.as_real("p.x", x) == x
    assert values.as_real("p.x", repr(x)) == x


@given(st.text().filter(lambda t: _not_float(t)))
def test_a_text_that_is_no_number_is_refused_naming_variable_and_value(text):
    with pytest.raises(ValueError, match=r"^p\.x=.* is not a real number$"):
        values.as_real("p.x", text)


def _not_float(text):
    try:
        float(text)
    except ValueError:
        return True
    return False


@given(st.integers(-(2 ** 31) + 1, 2 ** 31 - 1))
def test_an_integer_is_a_whole_number_within_32_bits_as_int_float_or_text(k):
    assert values.as_int("c.n", k) == k
    assert values.as_int("c.n", float(k)) == k
    assert values.as_int("c.n", str(k)) == k


@pytest.mark.parametrize("bad", [0.5, -1.25, math.nan, math.inf, "three", "0_5", "1e", None])
def test_what_is_no_whole_number_is_refused(bad):
    with pytest.raises(ValueError, match=r"^c\.n=.* is not an integer$"):
        values.as_int("c.n", bad)


@pytest.mark.parametrize("bad", [2 ** 31, -(2 ** 31) - 1, 2.0 ** 31, "3e9", "-2147483649"])
def test_a_whole_number_outside_an_fmi_integer_is_refused_naming_the_range(bad):
    with pytest.raises(ValueError, match=r"^c\.n=.* is outside the range of an FMI Integer, "
                                         r"\[-2147483648, 2147483647\]$"):
        values.as_int("c.n", bad)


@pytest.mark.parametrize("edge", [-(2 ** 31), 2 ** 31 - 1, "-2147483648", "2147483647"])
def test_the_ends_of_an_fmi_integer_are_integers(edge):
    assert values.as_int("c.n", edge) == int(edge)


@pytest.mark.parametrize("given_value,expected", [(True, True), (False, False), (1, True), (0, False), (1.0, True),
                                                  (0.0, False), ("true", True), (" FALSE ", False), ("1", True),
                                                  ("0", False), (np.int64(1), True)])
def test_a_boolean_is_true_false_or_one_zero(given_value, expected):
    assert values.as_bool("g.on", given_value) is expected


@pytest.mark.parametrize("bad", [2, -1, 0.5, "yes", "", None, 2.0])
def test_anything_else_is_no_boolean(bad):
    with pytest.raises(ValueError, match=r"^g\.on=.* is not a Boolean \(true/false\)$"):
        values.as_bool("g.on", bad)


@given(finite, finite, finite)
def test_a_value_within_its_declared_bounds_passes_and_outside_is_refused_naming_the_bound(lo, hi, x):
    lo, hi = min(lo, hi), max(lo, hi)
    var = Var("Real", lo, hi)
    if lo <= x <= hi:
        values.check_value("p.c_t", var, x)
    elif x < lo:
        with pytest.raises(ValueError, match=r"p\.c_t=.* is invalid: it must be >= .* \(its declared min\)"):
            values.check_value("p.c_t", var, x)
    else:
        with pytest.raises(ValueError, match=r"p\.c_t=.* is invalid: it must be <= .* \(its declared max\)"):
            values.check_value("p.c_t", var, x)


def test_the_bounds_are_inclusive_and_written_as_the_description_writes_them():
    values.check_value("c.mode", Var("Integer", 0, 4), 4)
    values.check_value("c.mode", Var("Integer", 0, 4), 0)
    with pytest.raises(ValueError, match=r"c\.mode=5\.0 is invalid: it must be <= 4 \(its declared max\)"):
        values.check_value("c.mode", Var("Integer", 0, 4), 5)
    with pytest.raises(ValueError, match=r"p\.m=-0\.5 is invalid: it must be >= 0\.0 \(its declared min\)"):
        values.check_value("p.m", Var("Real", 0, None), -0.5)
    with pytest.raises(ValueError, match=r"it must be >= 1e-06"):
        values.check_value("p.m", Var("Real", "1e-06", None), 0.0)
    with pytest.raises(ValueError, match="is not an integer"):
        values.check_value("c.mode", Var("Enumeration", 0, 4), 1.5)
    with pytest.raises(ValueError, match="is not a Boolean"):
        values.check_value("c.on", Var("Boolean"), 3)
    values.check_value("c.on", Var("Boolean", 0, 0), True)       # a Boolean has no bounds to meet


@pytest.mark.parametrize("given_value,number", [("true", 1.0), ("False", 0.0), ("2.5", 2.5), (3, 3.0), ("x", None),
                                                (None, None)])
def test_as_number_reads_the_ssv_text_of_booleans_and_numbers(given_value, number):
    assert values.as_number(given_value) == number


@pytest.mark.parametrize("given_value,text", [("0.5", "0.5"), (0.5, "0.5"), ("abc", "'abc'"), (3, "3")])
def test_a_value_is_shown_as_a_number_whatever_its_source(given_value, text):
    assert values.shown(given_value) == text


# ---------------------------------------------------------------------------- outputs
def test_a_result_takes_csv_or_npz_and_names_the_extension_otherwise(tmp_path):
    for suffix in (".csv", ".npz", ".CSV"):
        outputs.check_output_path(tmp_path / f"r{suffix}", "output", outputs.RESULT_FORMATS)
    with pytest.raises(ValueError, match=r"output '.*r\.txt' has the extension '\.txt': it is written as \.csv, "
                                         r"\.npz \(the extension picks the format\)"):
        outputs.check_output_path(tmp_path / "r.txt", "output", outputs.RESULT_FORMATS)
    with pytest.raises(ValueError, match="has no extension"):
        outputs.check_output_path(tmp_path / "r", "output", outputs.RESULT_FORMATS)
    outputs.check_output_path(tmp_path / "r.anything", "plot", None)


def test_a_path_under_a_missing_folder_is_written_where_the_nearest_folder_is_writable(tmp_path):
    outputs.check_output_path(tmp_path / "new" / "deeper" / "r.csv", "output", outputs.RESULT_FORMATS)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match=r"cannot be written: '.*file' is not a writable folder"):
        outputs.check_output_path(tmp_path / "file" / "r.csv", "output", outputs.RESULT_FORMATS)


def test_two_outputs_on_one_file_and_an_output_over_the_input_are_refused(tmp_path):
    archive = tmp_path / "system.ssp"
    archive.write_bytes(b"PK")
    with pytest.raises(ValueError, match=r"output '.*system\.ssp' would overwrite the input"):
        outputs.check_output_paths({"output": archive}, [archive])
    with pytest.raises(ValueError, match=r"plot '.*r\.csv' is the same file as output '.*r\.csv': give them"):
        outputs.check_output_paths({"output": tmp_path / "r.csv", "plot": tmp_path / "r.csv"})
    outputs.check_output_paths({"output": tmp_path / "r.csv", "plot": None, "its metadata": tmp_path / "r.json"},
                               [archive], {"output": outputs.RESULT_FORMATS})


def test_the_formats_of_each_output_are_checked_after_the_clashes(tmp_path):
    with pytest.raises(ValueError, match="has the extension '.txt'"):
        outputs.check_output_paths({"output": tmp_path / "r.txt"}, [], {"output": outputs.RESULT_FORMATS})


def test_a_result_writes_its_meta_json_beside_it_and_a_stream_writes_the_result_only(tmp_path):
    assert outputs.meta_path(tmp_path / "r.csv") == tmp_path / "r.meta.json"
    assert outputs.csv_outputs(tmp_path / "r.csv") == {"output": tmp_path / "r.csv",
                                                       "its metadata": tmp_path / "r.meta.json"}
    assert outputs.csv_outputs(None) == {}
    assert outputs.meta_path("-") is None and outputs.csv_outputs("-") == {"output": "-"}
    assert outputs.is_stream("-") and not outputs.is_stream(tmp_path / "r.csv")


def test_matplotlibs_formats_are_the_plots():
    formats = outputs.plot_formats()
    assert {".png", ".svg", ".pdf"} <= set(formats) and all(f.startswith(".") for f in formats)


# ------------------------------------------------------------- what mutation testing asked for
@pytest.mark.parametrize("var,value,message", [
    (Var("Boolean"), "maybe", "c.x='maybe' is not a Boolean (true/false)"),
    (Var("Boolean"), 2, "c.x=2 is not a Boolean (true/false)"),
    (Var("Integer"), "abc", "c.x='abc' is not an integer"),
    (Var("Integer"), 1.5, "c.x=1.5 is not an integer"),
    (Var("Real"), "abc", "c.x='abc' is not a real number"),
    (Var("Real", None, 1.0), 2, "c.x=2.0 is invalid: it must be <= 1.0 (its declared max)"),
    (Var("Integer", None, 4), 7, "c.x=7.0 is invalid: it must be <= 4 (its declared max)"),
])
def test_every_refusal_names_the_variable_and_the_value_as_given(var, value, message):
    with pytest.raises(ValueError) as refused:
        values.check_value("c.x", var, value)
    assert str(refused.value) == message


def test_the_bounds_check_refuses_a_value_that_is_no_number_naming_it():
    with pytest.raises(ValueError) as refused:
        values.check_declared_bounds("p.m", Var("Real", 0, 1), "abc")
    assert str(refused.value) == "p.m='abc' is not a real number"


def test_a_path_the_policy_refuses_is_no_stream(tmp_path):
    assert not outputs.is_stream(tmp_path)                   # a folder: refused, not a stream


def test_the_default_name_of_an_output_is_output(tmp_path):
    with pytest.raises(ValueError) as refused:
        outputs.check_output_path(tmp_path / "r.txt", formats=outputs.RESULT_FORMATS)
    assert str(refused.value).startswith(f"output {str(tmp_path / 'r.txt')!r} has the extension")


def test_a_bare_file_name_is_written_in_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    outputs.check_output_path("r.csv", "output", outputs.RESULT_FORMATS)


def test_outputs_after_an_absent_one_are_checked_and_each_named_as_what_it_is(tmp_path):
    archive = tmp_path / "system.ssp"
    archive.write_bytes(b"PK")
    with pytest.raises(ValueError) as refused:
        outputs.check_output_paths({"plot": None, "output": archive}, [archive])
    assert str(refused.value) == f"output {str(archive)!r} would overwrite the input {str(archive)!r}"
    with pytest.raises(ValueError) as refused:
        outputs.check_output_paths({"output": tmp_path / "r.csv", "plot": tmp_path / "r.txt"}, [],
                                   {"plot": (".png",)})
    assert str(refused.value).startswith(f"plot {str(tmp_path / 'r.txt')!r} has the extension '.txt'")


def test_standard_output_is_no_file_of_the_folder_even_one_named_minus(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "-").write_text("an input that happens to be called -")
    outputs.check_output_paths({"output": "-"}, [tmp_path / "-"])
