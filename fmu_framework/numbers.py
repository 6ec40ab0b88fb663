"""One grammar for numbers written as text, wherever they come from: ``-v``, the command-line
options, CSV cells, TOML strings, an .ssv or .ssd attribute.

A number is decimal or scientific notation in ASCII digits, ``[+-]digits[.digits][e[+-]digits]``
(``.5`` and ``5.`` too), or ``inf`` / ``nan`` (either sign, any case) where a value may be
non-finite. Python's ``float()`` also reads ``0_5`` (as 5), ``infinity``, other scripts' digits
and blanks around the digits; none of them is a number here, so that the same text means the
same number in every file and option. A whole number is a number with no fraction (``4``,
``4.0``, ``4e0``), and an FMI Integer lies in [-2147483648, 2147483647].
"""
from __future__ import annotations

import math
import numbers
import re
from typing import Any

#: decimal or scientific notation, ASCII digits only (the XML Schema's xs:double lexical form
#: less its INF/NaN spellings, which :data:`NON_FINITE` gives)
UNSIGNED = r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
DECIMAL = re.compile(rf"[+-]?{UNSIGNED}\Z", re.ASCII)
NON_FINITE = re.compile(r"[+-]?(?:inf|nan)\Z", re.IGNORECASE | re.ASCII)
#: a negative number of the grammar (the command line reads it as a value, not an option)
NEGATIVE = re.compile(rf"-(?:{UNSIGNED}|(?i:inf|nan))\Z", re.ASCII)
#: the range of an FMI Integer (fmi2Integer / fmi3Int32)
INT_MIN, INT_MAX = -2 ** 31, 2 ** 31 - 1


def read_number(text: Any, finite: bool = False) -> float:
    """``text`` as a float by the one grammar above (a number, not text, is taken as it is);
    ValueError saying what the text is not. ``finite``: refuse inf and nan too."""
    given = isinstance(text, numbers.Real) and not isinstance(text, bool)   # numpy's too; a Boolean is no number
    if not (given or isinstance(text, str) and is_number_text(text)):
        raise ValueError(f"{text!r} is not a number (decimal or scientific notation"
                         f"{'' if finite else ', inf or nan'})")
    value = float(text)
    if finite and not math.isfinite(value):
        raise ValueError(f"{text!r} is not a finite number")
    return value


def is_number_text(text: str) -> bool:
    """Whether ``text`` is a number by the grammar (the command line reads ``-1e-3`` and ``-inf``
    as values, not as options)."""
    return bool(DECIMAL.match(text) or NON_FINITE.match(text))


def read_whole_number(text: Any) -> int:
    """``text`` as an int by the grammar (a number with no fraction, within an FMI Integer's
    range); ValueError saying what it is not."""
    value = read_number(text, finite=True)
    if value != int(value):
        raise ValueError(f"{text!r} is not a whole number")
    if not INT_MIN <= value <= INT_MAX:
        raise ValueError(f"{text!r} is outside the range of an FMI Integer, [{INT_MIN}, {INT_MAX}]")
    return int(value)


def whole_number_option(text: str) -> int:
    """A command-line option's whole number (argparse ``type``): the blanks around its text
    dropped, as in every field, then :func:`read_whole_number`."""
    return read_whole_number(text.strip())


def exclusive_bound(declared_min: float) -> float | None:
    """The exclusive bound b that a declared min stands for, where it is the least double above
    a b written much shorter (FMI 2.0 has no exclusive bounds: a min > 0 is declared 5e-324,
    a min > 1e-12 as 1.0000000000000002e-12); None for any other min."""
    value = float(declared_min)
    below = math.nextafter(value, -math.inf)
    return below if below == 0.0 or len(repr(below)) + 8 <= len(repr(value)) else None
