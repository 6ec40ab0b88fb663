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
    """value(name, default): ``component.variable`` as a run uses it (SystemInfo.value_of: the
    user's value, else the set's, else the FMU's start, else ``default``)."""
    return lambda name, default: system.value_of(parameter_set, values, name, default)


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


def check_variant(system, base_set, values: dict, start: float | None = None) -> None:
    """What ``run`` and every sweep variant are checked by, before anything runs (ValueError
    naming the value), whatever the source of the values (-v, a grid, a CSV or TOML file): the
    times (cosim.run.resolve_run; ``values`` may hold step_size and stop_time, ``start`` is
    run's --start), every value
    against its variable's type and declared bounds, the adaptive step budget
    (cosim.rules.refuse: the FMU packages' rules), values the run would not use (:func:`check_effective`)."""
    from cosim import rules
    from cosim.run import resolve_run
    from cosim.system import RUN_KEYS
    given = {k: v for k, v in values.items() if k not in RUN_KEYS}
    run = resolve_run(system, base_set, given, values.get("step_size"), start, values.get("stop_time"),
                      "gauss-seidel", grid=False)
    rules.refuse(run)
    check_effective(system, base_set, values)


def check_effective(system: SystemInfo, parameter_set: str, values: dict):
    """ValueError for a user's value that the run would not use: a parameter the FMU's
    inert-parameter table (``FmuSpec.inert``) declares inert under the run's values (the set's,
    with the user's on top). The set's own values are never refused."""
    from fmu_framework.table import inert_reason
    from ssp.wiring import SPECS
    for comp, info in system.components.items():
        spec = SPECS.get(Path(info.source).stem)
        given = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(f"{comp}.")}
        if spec is None or not spec.inert or not given:
            continue

        def value(name, default, comp=comp):
            return system.value_of(parameter_set, values, f"{comp}.{name}", default)
        for name, given_value in given.items():
            why = inert_reason(spec.inert, value, name)
            if why is not None:
                raise ValueError(f"{comp}.{name}={given_value!r} would have no effect: {why}")
