"""The registry of runners: the same SSP package run by the project master and by other tools,
each behind one signature and one result type.

``RUNNERS[name].run(package, parameter_set, step_size, stop_time) -> RunResult``. Registered:

* ``master``, ``master-jacobi`` — the project master (cosim.master), Gauss-Seidel or Jacobi;
* ``fmpy-container`` — ``fmpy simulate SSP``: the container FMU at the archive root, the set's
  values given as start values;
* ``fmpy-ssp`` — fmpy's minimal SSP runner ``fmpy.ssp.simulation.simulate_ssp``;
* ``libcosim`` — libcosim through libcosimpy, CSV through its file observer;
* ``ecos``, ``ecos-cli`` — Vico ecos through ecospy in-process, and its ``ecos`` CLI (a
  non-Python host: a clean environment for native FMUs; for pythonfmu ones libpython preloaded
  and the venv's site-packages on PYTHONPATH, :func:`host_env`);
* ``omsimulator``, ``omsimulator-cli`` — OpenModelica's OMSimulator, its Python API (in a child
  process) and its C++ CLI;
* ``c-host`` — the project's own C host (cosim.c_host), Gauss-Seidel like the project master,
  with no Python in its process.

One file per tool (:mod:`.project_master`, :mod:`.fmpy_tools`, :mod:`.libcosim`, :mod:`.ecos`,
:mod:`.omsimulator`, :mod:`.c_host`), behind this registry; what several share is in :mod:`.common`.

A tool that cannot run on this machine raises :class:`ToolUnavailable`. Step orders differ:
libcosim, ecos and fmpy's minimal runner step every FMU and then exchange (Jacobi), so the
controller sees the plant one communication step late; the project master (default) and fmpy's
container exchange along the signal flow first (Gauss-Seidel); ``master-jacobi`` reproduces the
Jacobi masters. Adding a tool: write ``run_<tool>(package, parameter_set, step_size,
stop_time) -> dict of columns`` in a file of its own, register it with :func:`register` and
import the file below; ``Runner.run`` wraps it
in a temporary folder of its own (:func:`own_temp_folder`) and returns a :class:`RunResult`.
"""
from __future__ import annotations

from . import c_host, ecos, fmpy_tools, libcosim, omsimulator, project_master  # each registers its runners
from .common import (
                     PLANT_OUTPUTS,
                     Package,
                     ToolCrashed,
                     ToolUnavailable,
                     check_process,
                     chosen_set,
                     ecos_cli_env,
                     host_env,
                     libpython_path,
                     needs_python,
                     own_temp_folder,
)
from .ecos import ecos_executable, run_fmu_in_ecos, run_fmu_in_ecos_cli
from .fmpy_tools import run_fmpy_cli
from .libcosim import run_fmu_in_libcosim
from .omsimulator import omsimulator_home
from .registry import RUNNERS, Runner, RunResult, ToolFunction, register

__all__ = ["PLANT_OUTPUTS", "RUNNERS", "Package", "RunResult", "Runner", "ToolCrashed",
           "ToolFunction", "ToolUnavailable", "c_host", "check_process", "chosen_set", "ecos",
           "ecos_cli_env", "ecos_executable", "host_env", "needs_python", "fmpy_tools", "libcosim", "libpython_path",
           "omsimulator", "omsimulator_home", "own_temp_folder", "project_master", "register",
           "run_fmpy_cli", "run_fmu_in_ecos", "run_fmu_in_ecos_cli", "run_fmu_in_libcosim"]
