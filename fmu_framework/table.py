"""The variable table of an FMU and the checks of its values: what both flavours, the build and
the masters read, with numpy and the standard library alone (no pythonfmu: native-only code
imports this, not the pythonfmu runtime).

One table per FMU. Each FMU's ``variables.py`` lists its variables as :class:`Variable` rows
(name, causality, variability, type, unit, start, min/max, index range, description). The table
drives everything about the interface: the pythonfmu runtime (fmu_framework.runtime) registers
and lays out the variables from it, the native build generates its C tables from it
(fmu_framework.native_description), the build writes units, bounds and output dependencies
into modelDescription.xml from it.

The build copies this file into each pythonfmu FMU as ``<package>/fmu_table.py``; in the source
tree ``<package>/fmu_table.py`` re-exports it.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the values of the FMUs' read-only ``kernel`` variables, and the build option's choices: C
#: where a compiler works / C required / numpy only
DEFAULT_VARIABILITY = {"input": "continuous", "output": "continuous", "parameter": "tunable",
                       "calculatedParameter": "fixed", "local": "continuous"}


BUILD_CONFIG = "fmu_build.json"     # resources/<this>: sizes, default experiment, version


#: the framework's refusal texts, declared once: this runtime formats them (:func:`say`), the
#: native FMI layer (fmu_framework/c/fmu_instance.c) prints the same words through the MSG_*
#: formats the build generates into fmu_messages.h (fmu_framework.cgen.messages)
MESSAGES = {
    "not_finite": "{name:s}={value!r} is invalid: it must be finite",
    "below": "{name:s}={value!r} is invalid: it must be {op:s} {bound:s}",
    "above": "{name:s}={value!r} is invalid: it must be <= {bound:s}",
    "invalid_settings": "cannot {when:s}: invalid setting(s): {reasons:s}",
    "invalid_step": "step_size={h!r} at t={t!r} is invalid: it must be finite and > 0",
    "output_not_finite": "output {name:s}={value!r} is not finite: the current inputs and parameters "
                         "(gains, set-points) drive it out of range; the FMU refuses to step on from it",
}


def format_message(template: str, values: dict) -> str:
    """A catalogue's ``template`` (every FMU's messages.py, :data:`MESSAGES`) with ``values``
    in its fields; a double field's (``{x!r}``) value as a Python float (numpy's scalars would
    repr as np.float64(...)), as the native flavour writes it."""
    import string
    doubles = {name for _, name, _, conversion in string.Formatter().parse(template) if conversion == "r"}
    return template.format(**{k: float(v) if k in doubles else v for k, v in values.items()})


def say(key: str, **values: Any) -> str:
    """The framework's message ``key`` with ``values`` in its fields."""
    return format_message(MESSAGES[key], values)


@dataclass(frozen=True)
class Inert:
    """A rule of an FMU's inert-parameter table (declared next to its variable table): the
    ``parameters`` (table rows) have no effect on any output while the rule holds.

    ``condition``: when, in words (docs/interfaces.md prints it); ``reason(value)``: the reason
    they are inert under the current values, or None where the rule does not hold (``value(name,
    default)`` gives a parameter's number: the user's, else the set's, else ``default``, pass
    the row's start); ``beyond``: for indexed rows, the count parameter above which an index is
    inert (``peg_x[k]`` for k > peg_count), the rule then holding for those indices only."""
    parameters: tuple[str, ...]
    condition: str
    reason: Callable[[Callable[[str, float], float]], str | None]
    beyond: str | None = None


@dataclass(frozen=True)
class InputUse:
    """A rule of an FMU's input-use table (declared next to its variable table): under
    ``condition`` (in words) the FMU reads the ``inputs`` (table rows, every index), so an
    archive that leaves one unconnected runs it from the input's start value. ``applies(value)``
    says whether the rule holds under the run's values (``value`` as for :class:`Inert`);
    ``otherwise``: what the FMU does then, for the warning. An FMU cannot see its connections:
    the master checks the rule (cosim.rules.connection_warnings)."""
    inputs: tuple[str, ...]
    condition: str
    applies: Callable[[Callable[[str, float], float]], bool]
    otherwise: str


def inert_reason(rules: Sequence[Inert], value: Callable[[str, float], float], name: str) -> str | None:
    """Why the parameter ``name`` (an FMI name, ``peg_x[3]``) has no effect under ``value``
    (see :class:`Inert`), or None where it has one."""
    row, _, index = name.partition("[")
    for rule in rules:
        if row not in rule.parameters:
            continue
        if rule.beyond is not None:
            count = int(value(rule.beyond, 0.0))
            if index and int(index.rstrip("]")) > count:
                return f"{rule.beyond} = {count}: the indices above it are not used"
            continue
        why = rule.reason(value)
        if why is not None:
            return why
    return None


@dataclass(frozen=True)
class State:
    """One row of a native FMU's continuous state vector (Model Exchange, FMI 2.0 section 3.2):
    the table row that holds the state (an output such as the plant's ``theta``, or a row of
    :attr:`ModelExchange.locals`) and the row that holds its derivative; ``derivative`` None:
    the native description adds the local ``der(<element>)`` in ``derivative_unit``."""
    row: str
    derivative: str | None = None
    derivative_unit: str | None = None


@dataclass(frozen=True)
class ModelExchange:
    """What a native FMU's model offers besides co-simulation (fmu_framework/c/fmu_model.h,
    "Model Exchange"): its continuous states in the order of the C model's state vector; the
    ``locals`` that hold states which are not rows of the FMU's table (native flavour only:
    appended after the table, so no value reference of the table moves); how many event
    indicators it has for the table's sizes (fixed at build time: ``event_indicators(sizes)``)
    and what each stands for (``indicator_layout``, in words, for the docs)."""
    states: tuple[State, ...]
    event_indicators: Callable[[dict], int]
    indicator_layout: str = ""
    locals: tuple = ()


class FmuInputError(ValueError):
    """A value set on the FMU is outside its domain; the message names variable and value."""


@dataclass(frozen=True)
class Variable:
    """One row of an FMU's variable table.

    ``size`` is None for a scalar, else the name of an index range (a key of the FMU's sizes,
    such as ``"n"`` or ``"n-1"``): the row then stands for ``name[1]`` .. ``name[size]`` and
    ``description`` may use ``{k}`` (the index) and ``{k1}`` (index + 1). ``min`` is inclusive
    unless ``min_exclusive``; ``max`` may name an index range (e.g. ``max="K"`` for a count of
    at most K build-time slots). ``depends_on`` (outputs): the table names of the inputs the output
    depends on, ``()`` for none. ``exposed``: the system's container FMU exposes it. ``start`` of
    an indexed row may be a tuple: the starts of its first elements, the last one repeated for
    the rest (``wp_x`` = (0, 10): a default path from x = 0 to x = 10).
    """

    name: str
    causality: str
    unit: str | None = None
    description: str = ""
    start: float | bool | None = None
    min: float | None = None
    max: float | str | None = None
    size: str | None = None
    type: str = "Real"
    variability: str | None = None
    min_exclusive: bool = False
    depends_on: tuple | None = None
    exposed: bool = False

    def count(self, sizes: dict) -> int:
        """How many FMI variables the row stands for (1 for a scalar)."""
        return 1 if self.size is None else int(sizes[self.size])

    def names(self, sizes: dict) -> list[str]:
        """The FMI names of this row: ``name`` or ``name[1]`` .. ``name[size]``."""
        if self.size is None:
            return [self.name]
        return [f"{self.name}[{k}]" for k in range(1, self.count(sizes) + 1)]

    def text(self, k: int) -> str:
        """The description of element ``k`` (1-based)."""
        return self.description.format(k=k, k1=k + 1)

    def start_of(self, i: int) -> Any:
        """The start value of element ``i`` (0-based)."""
        if isinstance(self.start, tuple):
            return self.start[min(i, len(self.start) - 1)]
        return self.start

    def starts(self, sizes: dict) -> list:
        """The start values of every element of the row."""
        return [self.start_of(i) for i in range(self.count(sizes))]

    def declared_min(self) -> float | None:
        """The min a model description declares: the least value the FMU accepts. FMI 2.0 has
        no exclusive bound, so an exclusive ``min`` is declared as the next double above it
        (a mass > 0 declares min 5e-324): an importer that checks bounds then refuses what the
        FMU refuses, and accepts what it accepts."""
        if self.min is None or not self.min_exclusive or isinstance(self.min, str):
            return self.min
        return math.nextafter(float(self.min), math.inf)

    def upper(self, sizes: dict) -> float | None:
        """The declared max, an index range's size where ``max`` names one."""
        return sizes[self.max] if isinstance(self.max, str) else self.max

    def check(self, name: str, value: Any, sizes: dict) -> Any:
        """The value as the row's type, or FmuInputError naming ``name`` and the value."""
        if self.type == "Boolean":
            return bool(value)
        x = checked_real(name, value, lower=self.min, lower_inclusive=not self.min_exclusive,
                         upper=self.upper(sizes))
        if self.type == "Integer" and x != int(x):
            raise FmuInputError(f"{name}={value!r} is invalid: it must be an integer")
        return int(x) if self.type == "Integer" else x


def expand(table: Sequence[Variable], sizes: dict) -> list[tuple[str, Variable, int]]:
    """Every FMI variable of a table in declaration order: (name, row, 0-based index)."""
    return [(name, row, i) for row in table for i, name in enumerate(row.names(sizes))]


def layout(table: Sequence[Variable], sizes: dict, causality: str) -> dict[str, slice]:
    """Row name -> slice of the array that holds the rows of ``causality`` in table order."""
    out, offset = {}, 0
    for row in table:
        if row.causality == causality:
            out[row.name] = slice(offset, offset + row.count(sizes))
            offset += row.count(sizes)
    return out


def model_description_extras(table: Sequence[Variable], sizes: dict) -> dict:
    """name -> unit, min, max, dependencies (FMI names), start: what pythonfmu cannot write (or
    writes rounded: a Real start of 17 significant digits comes out with 16)."""
    extras = {}
    for name, row, i in expand(table, sizes):
        deps = None
        if row.depends_on is not None:
            deps = [d for dep in row.depends_on
                    for d in next(r for r in table if r.name == dep).names(sizes)]
        extras[name] = {"unit": row.unit, "min": row.declared_min(), "max": row.upper(sizes), "depends_on": deps,
                        "start": row.start_of(i) if row.causality in ("parameter", "input") else None}
    return extras


def checked_real(name: str, value: Any, *, lower: float | None = None, lower_inclusive: bool = True,
                 upper: float | None = None) -> float:
    """Return float(value) or raise FmuInputError naming the variable and the value."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FmuInputError(f"{name}={value!r} is not a real number") from None
    if not math.isfinite(x):
        raise FmuInputError(say("not_finite", name=name, value=x))
    if lower is not None and (x < lower or (x == lower and not lower_inclusive)):
        raise FmuInputError(say("below", name=name, value=x, op=">=" if lower_inclusive else ">", bound=repr(lower)))
    if upper is not None and x > upper:
        raise FmuInputError(say("above", name=name, value=x, bound=repr(upper)))
    return x


def block_indices(vrs: Sequence[int], lo: int, size: int) -> slice | np.ndarray | None:
    """vrs - lo if every vr lies in [lo, lo + size): a slice for a run of consecutive ones (a
    view, not a gather), else an index array; None otherwise."""
    idx = np.asarray(vrs, dtype=np.intp) - lo
    if not (idx.size and idx.min() >= 0 and idx.max() < size):
        return None
    if np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


KERNEL_CHOICES = ("auto", "c", "numpy")   # C where a compiler works / C required / numpy only


KERNEL_CODES = {"numpy": 0, "c": 1}

