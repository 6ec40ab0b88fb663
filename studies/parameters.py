"""What a user's values mean for a run: the value each parameter takes, the set-points the
controller received, and the values that would have no effect (refused, never dropped).

Shared by ``run`` and ``sweep`` (names themselves are resolved by :meth:`SystemInfo.resolve`),
so that both refuse the same things.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.system import SystemInfo


def effective(system: SystemInfo, parameter_set: str, values: dict):
    """value(name, default): ``component.variable`` as a run uses it - the user's value, else
    the set's, else ``default`` - as a float (Booleans as 0/1)."""
    base = system.set_values(parameter_set)

    def value(name, default):
        return float(_number(values.get(name, base.get(name, default))))
    return value


def received_references(result, system: SystemInfo, parameter_set, values) -> dict:
    """{"v_ref", "xi_ref"}: the set-points the controller used - constants from its parameters,
    the recorded inputs where reference_source = 1, None where the outer loop is off."""
    value = effective(system, parameter_set, values)
    if not value("controller.outer_loop", 1.0):
        return {"v_ref": None, "xi_ref": None}
    if value("controller.reference_source", 0.0) == 1.0:
        return {k: result[f"controller.{k}_in"] if f"controller.{k}_in" in result.dtype.names
                else value(f"controller.{k}_in", np.nan) for k in ("v_ref", "xi_ref")}
    return {k: value(f"controller.{k}", np.nan) for k in ("v_ref", "xi_ref")}


def check_effective(system: SystemInfo, parameter_set: str, values: dict):
    """ValueError for a user's value that the run would not use (a parameter another one
    makes ineffective, as the FMU's build spec declares: ``FmuSpec.ignored``)."""
    from ssp.wiring import SPECS
    base = system.set_values(parameter_set)
    for comp, info in system.components.items():
        spec = SPECS.get(Path(info.source).stem)
        given = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(f"{comp}.")}
        if spec is None or spec.ignored is None or not given:
            continue
        current = {**{k.split(".", 1)[1]: v for k, v in base.items() if k.startswith(f"{comp}.")},
                   **given}
        try:
            ignored = spec.ignored({k: _number(v) for k, v in current.items()})
        except (TypeError, ValueError, OverflowError):
            continue              # a value the FMU itself refuses (NaN, text), with its name
        for name, value in given.items():
            row = name.split("[", 1)[0]
            if row in ignored:
                raise ValueError(f"{comp}.{name}={value!r} would have no effect: {ignored[row]}")


def _number(value):
    """A parameter value as a number (booleans, also as the text an .ssv holds, as 1/0);
    anything else as given (the FMU names what is wrong with it)."""
    text = str(value).strip().lower()
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return float(value)
    except (TypeError, ValueError):
        return value
