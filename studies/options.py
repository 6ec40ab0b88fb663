"""Types of the command-line options: each refuses a bad value with argparse's one line
(``argument --workers: -1 is invalid: ...``, exit code 2) before the command starts. Text becomes
a number by the one grammar of fmu_framework.numbers (decimal or scientific notation: ``0_5`` is
no number), the blanks around the option's text dropped first, as in every field."""
from __future__ import annotations

import argparse
import math

from fmu_framework.numbers import read_number, read_whole_number


def positive_int(text: str) -> int:
    """A whole number >= 1 (workers, variant counts)."""
    try:
        value = read_whole_number(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: it must be a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be a whole number >= 1")
    return value


def finite_number(text: str) -> float:
    """A finite number (start time)."""
    try:
        value = read_number(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: it must be a number (decimal or "
                                         "scientific notation)") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be a finite number")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0 (steps, stop times, time limits)."""
    value = finite_number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be > 0")
    return value


def item_key(item) -> str:
    """What makes two items of a repeatable option the same: a NAME=VALUE item's name (a
    (name, value) pair's name), any other item itself."""
    if isinstance(item, tuple):
        return str(item[0])
    return str(item).partition("=")[0].strip() if "=" in str(item) else str(item).strip()


class AppendOnce(argparse._AppendAction):
    """``action="append"`` that refuses an item given twice (by :func:`item_key`), naming the
    option and both items: every repeatable option of the command line is one of these."""

    def __call__(self, parser, namespace, values, option_string=None):
        for item in getattr(namespace, self.dest, None) or []:
            if item_key(item) == item_key(values):
                shown = [("=".join(map(str, x)) if isinstance(x, tuple) else str(x)) for x in (item, values)]
                parser.error(f"argument {'/'.join(self.option_strings)}: {item_key(values)} is given twice "
                             f"({shown[0]!r} and {shown[1]!r}): give it once")
        super().__call__(parser, namespace, values, option_string)
