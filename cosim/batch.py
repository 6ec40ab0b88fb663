"""Many variants of one archive in one process, results in memory (:func:`run_batch`): what a
fit's model evaluations and a sweep's workers need, with what :func:`cosim.master.simulate`
reuses between runs (the FMUs loaded once and reset, the archive read once, the exchange plan
built once per load), and of each run only the signals asked for.

A variant is {"component.variable": value} over the base set (names as :meth:`SystemInfo.resolve`
takes them: ``plant.c_t`` sets every link). A variant that fails is a record saying why, never
an exception: the batch goes on.
"""
from __future__ import annotations

import os
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .instance import SimulationError
from .master import simulate
from .notices import SimulationWarning
from .system import SystemInfo, as_system


@dataclass
class BatchRun:
    """One variant's outcome: its values, "ok" or "failed" (``error`` says why, ``exception``
    is the SimulationError: timed out, interrupted), the asked signals over time ({"time": ...,
    name: ...}; a failed run's rows up to the failure), what the run warned of, and with every
    signal asked for (``signals`` None) the run's whole result (rows and metadata)."""
    values: dict
    status: str
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    error: str = ""
    exception: SimulationError | None = None
    result: np.ndarray | None = None


def run_batch(ssp: SystemInfo | str | os.PathLike, variants: Iterable[dict], parameter_set: str | None = None,
              signals: Iterable[str] | None = None, stop_time: float | None = None,
              step_size: float | None = None, time_limit: float | None = None) -> list[BatchRun]:
    """Run every variant of ``parameter_set`` (default: the archive's default set) in this
    process; ``signals``: the columns kept ("component.variable"; default every connector)."""
    system = as_system(ssp)
    wanted = None if signals is None else ["time", *signals]
    connectors = {f"{c}.{n}" for c, info in system.components.items() for n, _ in info.connectors}
    missing = [n for n in (wanted or [])[1:] if n not in connectors]
    if missing:
        raise ValueError(f"signal {missing[0]!r} is not a connector of {system.path.name} "
                         "(component.variable of a connector its SSD declares)")
    out = []
    for values in variants:
        out.append(_one(system, parameter_set, system.resolve(values), wanted, stop_time, step_size, time_limit))
    return out


def _one(system, parameter_set, values, wanted, stop_time, step_size, time_limit) -> BatchRun:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SimulationWarning)
        try:
            r = simulate(system, parameter_set, start_values=values, stop_time=stop_time, step_size=step_size,
                         time_limit=time_limit)
            run = BatchRun(values, "ok", _columns(r, wanted), result=r if wanted is None else None)
        except SimulationError as exc:
            partial = exc.partial if exc.partial is not None else np.zeros(0, dtype=[("time", "f8")])
            run = BatchRun(values, "failed", _columns(partial, wanted), error=str(exc), exception=exc,
                           result=partial if wanted is None else None)
    run.warnings = list(dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, SimulationWarning)))
    return run


def _columns(rows: np.ndarray, wanted: list[str] | None) -> dict[str, np.ndarray]:
    names = rows.dtype.names or ()
    if wanted is None:
        return {}                                  # the whole result is kept instead
    return {n: np.array(rows[n]) for n in wanted if n in names}
