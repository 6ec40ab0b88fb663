"""What a user's values mean for an archive: names resolved to ``component.variable``, the
parameter sets' values, and the values that would have no effect (refused, never dropped).

Shared by ``run`` and ``sweep``: a name means the same in both, and both refuse the same things.
"""
from __future__ import annotations

import functools
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from cosim.system import SystemInfo, archive_digest

#: run settings a variant may carry besides parameters
RUN_KEYS = ("step_size", "stop_time")


def default_set(system: SystemInfo) -> str:
    """The archive's default parameter set: the one SystemStructure.ssd binds."""
    return system.parameter_set_names[0]


def parameter_types(system: SystemInfo) -> dict:
    """{component: {parameter: FMI type}} of the archive's FMUs (read once per content)."""
    return _parameter_types(archive_digest(system.path), str(system.path))


@functools.lru_cache(maxsize=16)
def _parameter_types(_digest, path) -> dict:
    from fmpy import read_model_description

    from cosim.system import cached_system
    system = cached_system(path)
    params = {}
    with zipfile.ZipFile(path) as z, tempfile.TemporaryDirectory() as tmp:
        for comp, info in system.components.items():
            p = os.path.join(tmp, f"{comp}.fmu")
            with open(p, "wb") as f:
                f.write(z.read(info.source))
            md = read_model_description(p)
            params[comp] = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
    return params


def _candidates(key, params):
    """Every resolution of ``key``: one list of (component, variable) per component that has it."""
    if "." in key:
        comp, var = key.split(".", 1)
        pairs = [(comp, var)] if comp in params else []
    else:
        pairs = [(c, key) for c in params]
    resolved = []
    for comp, var in pairs:
        if var in params[comp]:
            resolved.append([(comp, var)])
        else:
            indexed = [v for v in params[comp] if v.startswith(var + "[")]
            if indexed:
                resolved.append([(comp, v) for v in indexed])
    return resolved


def qualify(values: dict, system: SystemInfo, unknown: str = "refuse") -> dict:
    """Resolve names to ``component.variable`` (an index-less per-link name means every link;
    a bare name is accepted when exactly one component has it) and refuse a parameter given
    twice under two names. ``unknown``: "refuse" (ValueError naming the key) or "pass" (keep
    the name as given: the master then says what is wrong with it, e.g. an input)."""
    params = parameter_types(system)
    out, given_as = {}, {}
    for key, value in values.items():
        if key in RUN_KEYS:
            out[key] = float(value)
            continue
        resolved = _candidates(key, params)
        if len(resolved) != 1:
            if unknown == "pass" and not resolved:
                resolved = [[tuple(key.split(".", 1)) if "." in key else ("", key)]]
            else:
                where = "several components have it" if resolved else "no such parameter"
                raise ValueError(f"parameter {key!r}: {where} (components: {', '.join(params)})")
        for comp, var in resolved[0]:
            name = f"{comp}.{var}" if comp else var
            if name in out:
                raise ValueError(f"parameter {key}={value!r} sets {name} again (given already as "
                                 f"{given_as[name]}={values[given_as[name]]!r}): give it once")
            out[name], given_as[name] = value, key
    return out


def set_values(system: SystemInfo, parameter_set: str) -> dict:
    """{"component.variable": value text} of a parameter set."""
    return {f"{comp}.{name}": value for comp, info in system.components.items()
            for name, _typ, value in info.parameter_sets.get(parameter_set, [])}


def effective(system: SystemInfo, parameter_set: str, values: dict):
    """value(name, default): ``component.variable`` as a run uses it - the user's value, else
    the set's, else ``default`` - as a float (Booleans as 0/1)."""
    base = set_values(system, parameter_set)

    def value(name, default):
        raw = values.get(name, base.get(name, default))
        text = str(raw).strip().lower()
        return 1.0 if text == "true" else 0.0 if text == "false" else float(raw)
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
    base = set_values(system, parameter_set)
    for comp, info in system.components.items():
        spec = SPECS.get(Path(info.source).stem)
        given = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(f"{comp}.")}
        if spec is None or spec.ignored is None or not given:
            continue
        current = {k.split(".", 1)[1]: v for k, v in base.items() if k.startswith(f"{comp}.")}
        current.update(given)
        try:
            ignored = spec.ignored({k: _number(v) for k, v in current.items()})
        except (TypeError, ValueError, OverflowError):
            continue              # a value the FMU itself refuses (NaN, text), with its name
        for name, value in given.items():
            row = name.split("[", 1)[0]
            if row in ignored:
                raise ValueError(f"{comp}.{name}={value!r} would have no effect: {ignored[row]}")


def _number(value):
    text = str(value).strip().lower()
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    try:
        return float(value)
    except (TypeError, ValueError):
        return value
