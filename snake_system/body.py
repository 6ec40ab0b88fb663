"""The snake of a system or of a result: its links, and its parameters (m, l, c_t, c_n per
link) as a parameter set of an archive binds them."""
from __future__ import annotations

import contextlib
from typing import Any

import numpy as np

from cosim.system import SystemInfo
from plant_fmu.snake_plant.model import SnakeParameters


def links_in_result(result: Any) -> int:
    """Number of links n of a run (from its plant.theta[i] columns)."""
    return sum(1 for name in result.dtype.names or () if name.startswith("plant.theta["))


def links_in_system(system: SystemInfo) -> int:
    """Links of the snake: the ``theta[i]`` outputs of the component that has them (0: none);
    counted once per system (a run asks three times)."""
    found = _link_counts.get(id(system))
    if found is None or found[0] is not system:
        found = (system, max((sum(1 for n in v if n.startswith("theta[")) for v in system.variables.values()),
                             default=0))
        if len(_link_counts) > 64:
            _link_counts.clear()
        _link_counts[id(system)] = found
    return found[1]


_link_counts: dict = {}


def has_snake(system: SystemInfo) -> bool:
    """Whether the system has a snake: a plant of two links or more."""
    return "plant" in system.components and links_in_system(system) >= 2


def body_meta(system: SystemInfo, parameter_set: str | None, start_values: dict | None = None) -> dict:
    """What a run's metadata says of the snake it moved: its link half lengths and mass (from
    the set and the start values), where the system has a snake (else nothing)."""
    if not has_snake(system):
        return {}
    with contextlib.suppress(ValueError):      # ModelInputError too: the FMU said why
        params = snake_parameters(system, parameter_set, start_values)
        return {"link_half_lengths": params.l.tolist(), "mass": float(params.m.sum())}
    return {}


def snake_parameters(system: SystemInfo, parameter_set: str | None,
                     start_values: dict | None = None) -> SnakeParameters:
    """The plant's SnakeParameters (m, l, c_t, c_n per link) as a parameter set of a system
    (cosim.system.SystemInfo) binds them and ``start_values`` ({"plant.l[2]": ...}) change
    them, the model's defaults where neither gives one; the number of links n is the system's."""
    given = tuple((k.split(".", 1)[1], float(v)) for k, v in (start_values or {}).items()
                  if k.startswith("plant.") and k.split(".", 1)[1].split("[")[0] in SnakeParameters.DEFAULTS)
    key = (id(system), parameter_set, given)
    found = _snakes.get(key)
    if found is not None and found[0] is system:
        return found[1]
    plant = system.components["plant"]
    n = links_in_system(system)
    values = {name: float(value) for name, _, value in plant.parameter_sets.get(parameter_set, [])}
    values.update(given)
    per_link = {name: np.array([values.get(f"{name}[{i}]", default) for i in range(1, n + 1)])
                for name, default in SnakeParameters.DEFAULTS.items()}
    params = SnakeParameters(**per_link)
    if len(_snakes) > 256:
        _snakes.clear()
    _snakes[key] = (system, params)                # read it, do not modify it (its arrays are shared)
    return params


_snakes: dict = {}
