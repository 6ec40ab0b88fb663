"""A value given for a variable, checked against what its model description declares (type,
min, max), by one rule for every source (``-v``, a sweep's grid, CSV or TOML file, the master
setting it): :func:`check_value` before a run, the same functions when the master sets it.

Text becomes a number by the one grammar of fmu_framework.numbers (decimal or scientific
notation, inf and nan), and an Integer lies within its FMI type's range.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fmu_framework.numbers import INT_MAX, INT_MIN, exclusive_bound, read_number


def check_value(name: str, info: Any, value: Any) -> None:
    """ValueError naming ``name`` unless ``value`` fits the variable ``info`` (a VariableInfo or
    fmpy's ScalarVariable): its type (an Integer a whole number, a Boolean true/false) and
    its declared min and max."""
    if info.type == "Boolean":
        as_bool(name, value)
        return
    if info.type in ("Integer", "Enumeration"):
        as_int(name, value)
    else:
        as_real(name, value)
    check_declared_bounds(name, info, value)


def as_number(value: Any) -> float | None:
    """A parameter value as a float (Booleans, also the text an .ssv holds, as 1/0), or None
    where it is not a number (the FMU or check_value names what is wrong with it)."""
    text = str(value).strip().lower()
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return read_number(value)
    except ValueError:
        return None


def shown(value: Any) -> str:
    """A value as a message shows it: a number as a number whatever its source (the text
    "0.5" of ``-v`` as 0.5, as a grid's 0.5), anything else as repr."""
    if isinstance(value, str):
        try:
            return repr(read_number(value))
        except ValueError:
            return repr(value)
    return repr(value)


def as_real(name: str, value: Any) -> float:
    """``value`` as a float, else ValueError naming ``name``."""
    try:
        return read_number(value)
    except ValueError:
        raise ValueError(f"{name}={shown(value)} is not a real number") from None


def check_declared_bounds(name: str, var: Any, value: Any) -> None:
    """ValueError naming the variable unless value lies within its declared min/max."""
    x = as_real(name, value)
    if var.min is not None and x < float(var.min):
        below = exclusive_bound(var.min) if var.type == "Real" else None
        if below is not None:                                     # an exclusive bound, as FMI 2.0 declares it
            raise ValueError(f"{name}={x!r} is invalid: it must be > {below!r} (its declared min is "
                             f"{float(var.min)!r}, the least double above {below!r})")
        raise ValueError(f"{name}={x!r} is invalid: it must be >= {_text(var.min, var.type)} (its declared min)")
    if var.max is not None and x > float(var.max):
        raise ValueError(f"{name}={x!r} is invalid: it must be <= {_text(var.max, var.type)} (its declared max)")


def _text(bound, type_name: str) -> str:
    """A declared bound as the model description writes it (an Integer's 4, a Real's 0.0)."""
    if isinstance(bound, str):
        return bound
    return str(int(bound)) if type_name != "Real" and float(bound).is_integer() else repr(float(bound))


def as_int(name: str, value: Any) -> int:
    """``value`` as a whole number (a float with no fraction too), else ValueError naming ``name``."""
    try:
        x = read_number(value)
    except ValueError:
        raise ValueError(f"{name}={shown(value)} is not an integer") from None
    if not (np.isfinite(x) and x == int(x)):
        raise ValueError(f"{name}={shown(value)} is not an integer")
    if not INT_MIN <= x <= INT_MAX:
        raise ValueError(f"{name}={shown(value)} is outside the range of an FMI Integer, "
                         f"[{INT_MIN}, {INT_MAX}]")
    return int(x)


def as_bool(name: str, value: Any) -> bool:
    """``value`` as a Boolean (true/false, 1/0), else ValueError naming ``name``."""
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise ValueError(f"{name}={shown(value)} is not a Boolean (true/false)")
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer, float)) and value in (0, 1):      # 1/0, not any other number
        return bool(value)
    raise ValueError(f"{name}={shown(value)} is not a Boolean (true/false)")
