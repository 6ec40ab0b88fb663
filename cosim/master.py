"""The project master: runs an SSP 1.0 package of FMI 2.0 co-simulation FMUs with fmpy.

Step order (fixed step h, communication points t_k = t_0 + k h), Gauss-Seidel on the signal flow:

1. The order of the exchanges comes from the graph of the ports (:mod:`cosim.graph`): the
   connections and each FMU's direct feed-through (ModelStructure/Outputs dependencies). An
   input is set after the output that feeds it is read, an output read after the inputs it
   depends on are set: plant -> (phi, phi_dot, xi, v) -> controller -> u -> plant (and through
   the guidance where there is one). So u_k = C(y_k): a sampled-data controller with
   zero-order hold and no extra delay. How the SSD lists components and connections does not
   matter; an algebraic loop over ports is refused, naming its ports.
2. Every connector is recorded at t_k (one row of the result), after all transfers.
3. Every component steps from t_k to t_k + h (fmi2DoStep).

With ``algorithm="jacobi"`` all outputs are read first and then all inputs set, as libcosim's and
ecos's fixed-step masters do: the feedback then sees the plant one step late. In both orders the
exchange at t_0 goes along the signal flow (as libcosim and ecos initialise).

Parameters: the chosen parameter set (the ssv ParameterSet name; default: the first binding of
each component, as libcosim does) is applied before initialisation, then ``start_values``
("component.variable" -> value) on top.

The pieces, one job a module: :mod:`cosim.run` (arguments -> a checked :class:`Run`),
:mod:`cosim.plan` (order and typed stages, built once; one communication point),
:mod:`cosim.loop` (the stepping loop, in Python or C), :mod:`cosim.loaded` (the FMUs of an
archive, loaded once and reset between runs), :mod:`cosim.pool` (the loaded systems kept between
calls), :mod:`cosim.outputs` (where results may be written); here :func:`simulate` puts them
together.
"""
from __future__ import annotations

import os
from collections.abc import Callable

from . import rules
from .instance import SimulationError
from .loaded import LoadedSystem
from .notices import FmuWarning, emit, emit_each
from .outputs import RESULT_FORMATS, check_output_paths, csv_outputs
from .pool import keep_loaded, release_loaded, take_loaded
from .results import SimulationResult, described
from .run import ALGORITHMS, Run, check_time_limit, resolve_run
from .system import SystemInfo, archive_digest

__all__ = ["ALGORITHMS", "LoadedSystem", "SimulationError", "release_loaded", "simulate"]


def simulate(ssp_path: SystemInfo | str | os.PathLike, parameter_set: str | None = None,
             start_values: dict | None = None,
             step_size: float | None = None, start_time: float | None = None,
             stop_time: float | None = None, output: str | os.PathLike | None = None,
             algorithm: str = "gauss-seidel", timings: dict | None = None,
             reuse: bool = True, time_limit: float | None = None,
             progress: Callable[[float], None] | None = None) -> SimulationResult:
    """Run the system (``ssp_path``: an archive's path or its :class:`SystemInfo`) and return a
    structured array: ``time`` and every connector as ``component.variable``, one row per
    communication point (t_0 ... t_end).

    ``parameter_set``: name of the ssv ParameterSet to apply (default: the first bound one);
    ``start_values``: {"component.variable": value} applied after it; ``step_size``,
    ``start_time``, ``stop_time`` override the SSD's. ``algorithm``: "gauss-seidel" (default,
    see the module docstring) or "jacobi". ``timings``: a dict filled with the wall seconds
    spent in each component's doStep, in the exchanges (``exchange``) and in the whole step
    loop (``loop``: those and the master's checks per step), and ``steps``.
    ``output``: also write the result (CSV, or npz by its extension; by the output policy of
    :mod:`cosim.outputs`) with a ``.meta.json`` side file holding units and the run settings.
    ``reuse``: keep the loaded FMUs for the next call on the same archive
    (:class:`LoadedSystem`: same results, less set-up; :func:`release_loaded` frees them);
    False frees them after the run. ``time_limit``: wall seconds the stepping may take; past
    it the run stops with SimulationError (``timed_out``, ``partial``). Warnings (an FMU's
    fmi2Warning messages, a bound of the sampled loop past which the result means nothing:
    :mod:`cosim.notices`) are raised as Python warnings (``SimulationWarning``), logged on the
    ``cosim`` logger and listed in ``result.meta["warnings"]``. Raises ValueError (bad arguments or archive) or
    SimulationError (an FMU refused a value or a step; ``.partial`` holds the rows computed so
    far). ``progress(t)``: told the simulated time reached, now and then while it steps (a
    progress bar's hook; ``run`` shows one on a terminal).
    """
    run = resolve_run(ssp_path, parameter_set, start_values, step_size, start_time, stop_time,
                      algorithm)
    check_output_paths(csv_outputs(output), inputs=[run.system.path],
                       formats={"output": RESULT_FORMATS})
    rules.refuse(run)
    check_time_limit(time_limit)
    said = emit_each(rules.warnings_of(run))
    loaded = take_loaded(run.system)
    try:
        rows = loaded.run(run, timings, time_limit, progress)
    finally:
        said += emit(loaded.warnings, FmuWarning)
    if reuse:
        keep_loaded(loaded)
    else:
        loaded.close()
    result = described(rows, _meta(run, start_values, loaded.order) | {"warnings": said})
    if output is not None:
        result.write(output)
    return result


def _meta(run: Run, start_values, order) -> dict:
    """What a run was, in full: the archive (its path and SHA-256), set, start values, times,
    step order, units, every parameter of every FMU with its value and source
    (SystemInfo.resolved), and what the rules of its models record (cosim.rules; the snake's:
    its link half lengths and mass). Enough to run it again, and to draw its scene."""
    meta = {"ssp": str(run.system.path), "archive_sha256": archive_digest(run.system.path),
            "parameter_set": run.parameter_set,
            "start_values": dict(start_values or {}), "start_time": run.start,
            "stop_time": run.stop, "step_size": run.step, "order": order,
            "algorithm": run.algorithm,
            "units": {"time": "s", **run.system.units()},
            "parameters": run.system.resolved(run.parameter_set, run.given_values())}
    return meta | rules.meta_of(run)
