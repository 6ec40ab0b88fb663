"""One grammar for numbers (fmu_framework/numbers.py): decimal or scientific notation in ASCII
digits, plus inf and nan where a value may be non-finite. Python's float() reads more; what it
reads beyond the grammar is refused."""
from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fmu_framework.numbers import DECIMAL, INT_MAX, INT_MIN, is_number_text, read_number, read_whole_number

#: texts Python's float() or int() reads that are no number here, one per kind
BEYOND_THE_GRAMMAR = ["0_5", "1_000.5", "1e1_0", "infinity", "-Infinity", "٣", "１"]
#: a number with blanks around it: no number to the grammar; a field (an option's value, a cell,
#: a list item) drops the blanks around its text first, so every field reads it as 5
PADDED = [" 5", "5 ", "\t5"]
#: texts nothing reads as a number
NO_NUMBER = ["", "0x10", "1e", "e5", ".", "-", "1.2.3", "five", "1,5", "nan(1)", "½", "+-1"]


@pytest.mark.parametrize("text", BEYOND_THE_GRAMMAR + PADDED + NO_NUMBER)
def test_a_text_outside_the_grammar_is_no_number(text):
    assert not is_number_text(text)
    with pytest.raises(ValueError, match="is not a number"):
        read_number(text)


@pytest.mark.parametrize("text", BEYOND_THE_GRAMMAR + PADDED)
def test_the_texts_beyond_the_grammar_are_ones_python_reads(text):
    """The list above is not made of strawmen: float() takes each of them."""
    float(text)


@given(st.from_regex(DECIMAL, fullmatch=True))
def test_every_text_of_the_grammar_is_the_number_float_reads(text):
    assert read_number(text) == float(text) or math.isnan(float(text))


@given(st.floats(allow_nan=False))
def test_the_shortest_repr_of_every_double_reads_back_to_it(x):
    assert read_number(repr(x)) == x


@given(st.text(alphabet="0123456789_.eE+- infatyINFATY٣", max_size=8))
def test_what_float_reads_beyond_the_grammar_is_refused_and_the_rest_agrees(text):
    try:
        expected = float(text)
    except ValueError:
        expected = None
    if is_number_text(text):
        assert expected is not None and (read_number(text) == expected or math.isnan(expected))
    else:
        with pytest.raises(ValueError):
            read_number(text)


@pytest.mark.parametrize("text", ["inf", "-inf", "+INF", "nan", "NaN", "-nan"])
def test_inf_and_nan_are_numbers_only_where_a_value_may_be_non_finite(text):
    assert not math.isfinite(read_number(text))
    with pytest.raises(ValueError, match="is not a finite number"):
        read_number(text, finite=True)


@pytest.mark.parametrize("text,value", [("4", 4), ("4.0", 4), ("4e0", 4), ("-2147483648", INT_MIN),
                                        ("2147483647", INT_MAX), ("+7", 7)])
def test_a_whole_number_is_a_number_with_no_fraction(text, value):
    assert read_whole_number(text) == value


@pytest.mark.parametrize("text,said", [("4.5", "is not a whole number"), ("2147483648", "outside the range"),
                                       ("-2147483649", "outside the range"), ("inf", "not a finite number"),
                                       ("0_5", "is not a number")])
def test_what_is_no_whole_number_is_refused_saying_why(text, said):
    with pytest.raises(ValueError, match=said):
        read_whole_number(text)


@pytest.mark.parametrize("given_value", [True, False])
def test_a_boolean_is_no_number(given_value):
    with pytest.raises(ValueError):
        read_number(given_value)


@pytest.mark.parametrize("declared,bound", [(5e-324, 0.0), (math.nextafter(1e-12, 1.0), 1e-12),
                                            (math.nextafter(2.5, 3.0), 2.5), (0.0, None), (1e-6, None),
                                            (5.583470535023831e-196, None), (0.30000000000000004, 0.3)])
def test_a_declared_min_stands_for_an_exclusive_bound_only_as_the_least_double_above_a_short_one(declared, bound):
    from fmu_framework.numbers import exclusive_bound
    assert exclusive_bound(declared) == bound
