"""A run's request, checked against its system before anything is loaded: :func:`resolve_run`
(archive, parameter set, start values, times, algorithm -> :class:`Run`, or ValueError naming
the bad argument), and the limits of a run (steps, result size, wall time)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .system import SystemInfo, as_system
from .values import check_value

ALGORITHMS = ("gauss-seidel", "jacobi")
#: largest result the master keeps in memory (rows x columns x 8 bytes)
MAX_RESULT_BYTES = 4 * 2 ** 30
MAX_STEPS = 10 ** 8


@dataclass
class Run:
    """A checked request: the system, the parameter set, overrides and the time grid."""
    system: SystemInfo
    parameter_set: str | None
    overrides: dict          # component -> {variable: value}
    start: float
    stop: float
    step: float
    times: np.ndarray
    algorithm: str

    def given_values(self) -> dict:
        """The run's start values as {"component.variable": value}."""
        return {f"{comp}.{name}": value for comp, values in self.overrides.items()
                for name, value in values.items()}

    def value(self, name: str, default: float | None = None) -> float | None:
        """``component.variable`` as the run sets it (the user's, the set's, the FMU's start:
        SystemInfo.value_of), ``default`` where none gives one."""
        return self.system.value_of(self.parameter_set, self.given_values(), name, default)


def check_experiment(start: float, stop: float, step: float) -> None:
    """ValueError naming the argument unless start < stop, 0 < step <= stop - start."""
    for name, value in (("start_time", start), ("stop_time", stop), ("step_size", step)):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name}={value!r} is invalid: it must be a finite number")
    if stop <= start:
        raise ValueError(f"stop_time={stop!r} is invalid: it must be > start_time={start!r}")
    if step <= 0:
        raise ValueError(f"step_size={step!r} is invalid: it must be > 0")
    if step > stop - start:
        raise ValueError(f"step_size={step!r} is invalid: it must be <= stop_time - start_time "
                         f"= {stop - start!r}")


def resolve_run(ssp_path: SystemInfo | str | os.PathLike, parameter_set: str | None,
                start_values: dict | None, step_size: float | None, start_time: float | None,
                stop_time: float | None, algorithm: str, grid: bool = True) -> Run:
    """Read the system and check every argument against it (ValueError naming the bad one).
    ``grid``: also build the time grid (False: only check, as a sweep does for every variant)."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm={algorithm!r} is unknown; use one of {', '.join(ALGORITHMS)}")
    system = as_system(ssp_path)
    exp = system.experiment
    start = exp.start_time if start_time is None else start_time
    stop = exp.stop_time if stop_time is None else stop_time
    h = exp.step_size if step_size is None else step_size
    check_experiment(start, stop, h)
    if parameter_set is None:
        parameter_set = system.parameter_set_names[0] if system.parameter_set_names else None
    elif parameter_set not in system.parameter_set_names:
        raise ValueError(f"parameter set {parameter_set!r} is not in {str(system.path)!r}; "
                         f"known: {', '.join(system.parameter_set_names) or 'none'}")
    overrides: dict[str, dict] = {}
    fed = {(ee, ec): (se, sc) for (se, sc, ee, ec) in system.connections}
    for key, value in (start_values or {}).items():
        comp, _, var = key.partition(".")
        if comp not in system.components or not var:
            raise ValueError(f"start value {key!r}: expected 'component.variable' with component "
                             f"one of {', '.join(system.components)}")
        if (comp, var) in fed:
            raise ValueError(f"start value {key}={value!r}: {key} is an input connected to "
                             f"{'.'.join(fed[comp, var])}, which sets it at every step")
        info = system.declared(comp, var)
        if info is not None and info.causality in ("parameter", "input"):
            try:
                check_value(var, info, value)
            except ValueError as exc:
                raise ValueError(f"{comp}.{exc}") from None
        overrides.setdefault(comp, {})[var] = value
    steps = (stop - start) / h
    if not steps <= MAX_STEPS:
        raise ValueError(f"step_size={h!r} is invalid: {stop - start!r} s would take {steps:.3g} "
                         f"steps, at most {MAX_STEPS:.0e}")
    n_steps = max(1, math.ceil(steps - 1e-9))
    # from the arithmetic, before anything is allocated: every connector is at most one column
    check_result_size(n_steps + 1, 1 + sum(len(c.connectors) for c in system.components.values()), h)
    times = start + h * np.arange(n_steps + 1) if grid else np.array([start, stop])
    times[-1] = stop
    return Run(system, parameter_set, overrides, start, stop, h, times, algorithm)


def check_result_size(rows: int, columns: int, step: float) -> None:
    """ValueError unless ``rows`` x ``columns`` doubles fit MAX_RESULT_BYTES."""
    size = rows * columns * 8
    if size > MAX_RESULT_BYTES:
        raise ValueError(f"the result would take {size / 2 ** 30:.1f} GiB ({rows} rows of {columns} "
                         f"columns at step_size={step!r}); at most {MAX_RESULT_BYTES / 2 ** 30:.0f} "
                         "GiB: shorten the run or lengthen the step")


def check_time_limit(time_limit: float | None) -> None:
    """ValueError naming ``time_limit`` unless it is None or a finite number of seconds > 0."""
    if time_limit is not None and not (isinstance(time_limit, (int, float))
                                       and math.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time_limit={time_limit!r} is invalid: it must be a finite number of "
                         "seconds > 0")
