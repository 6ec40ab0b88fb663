"""Types of the command-line options: each refuses a bad value with argparse's one line
(``argument --workers: -1 is invalid: ...``, exit code 2) before the command starts."""
from __future__ import annotations

import argparse
import math


def positive_int(text: str) -> int:
    """A whole number >= 1 (workers, variant counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: it must be a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be a whole number >= 1")
    return value


def finite_number(text: str) -> float:
    """A finite number (start time)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: it must be a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be a finite number")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0 (steps, stop times, time limits)."""
    value = finite_number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be > 0")
    return value
