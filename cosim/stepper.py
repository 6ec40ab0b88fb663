"""The master's stepping loop in C for systems of native FMUs (``c_host/stepper.c``).

:func:`native_loop` returns a :class:`NativeLoop` where every FMU of the run reports its errors
through its statuses (the native FMUs; pythonfmu ones log errors under fmi2OK, which only the
Python loop catches) and the system C compiler built the loop, else None: the master then
steps in Python (cosim.loop.step_loop). Same plan, same rows, same checks: the results are
bit for bit those of the Python loop (tests/cosim/test_stepper.py).
"""
from __future__ import annotations

import ctypes
import functools
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .compiled import compile_helper
from .fmpy_adapter import raw_function

SOURCE = Path(__file__).with_name("c_host") / "stepper.c"
CHUNK = 100          # steps of the first call: signals and the deadline are checked between calls
CALL_SECONDS = 0.02  # later calls step about this long (cosim.loop.next_chunk)
FAILED_STATUS, FAILED_NONFINITE = 1, 2
CALLS = {0: ("fmi2DoStep", 0), 1: ("fmi2GetReal", 1), 2: ("setting inputs", 1)}   # name, row offset


class Fmu(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("version", ctypes.c_int),
                ("do_step", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("set_real", ctypes.c_void_p)]


class Stage(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("fmu", ctypes.c_int), ("n", ctypes.c_int),
                ("vrs", ctypes.c_void_p), ("columns", ctypes.POINTER(ctypes.c_int)),
                ("sources", ctypes.POINTER(ctypes.c_int)), ("buffer", ctypes.c_void_p)]


@functools.lru_cache(maxsize=1)
def library() -> Any:
    """The compiled loop (None where it cannot be built here)."""
    try:
        lib = ctypes.CDLL(str(compile_helper(SOURCE, "libstepper.so", "library")))
    except (OSError, RuntimeError):           # no compiler, or the library does not load
        return None
    lib.stepper_run.restype = ctypes.c_int
    return lib


def _function_address(fmu: Any, names: tuple[str, ...]) -> list[int | None]:
    slave = fmu.slave if hasattr(fmu, "slave") else fmu
    return [ctypes.cast(raw_function(slave, n), ctypes.c_void_p).value for n in names]


def _indices(cols, width: int) -> np.ndarray:
    return np.arange(width, dtype=np.intc)[cols] if not isinstance(cols, np.ndarray) else cols.astype(np.intc)


class NativeLayout:
    """A plan as stepper.c's structures for its instances (``fmus``) and a result ``width``:
    built once per plan (the plan lives as long as its loaded instances), reused by every run."""

    def __init__(self, plan: Any, fmus: list, width: int):
        self.instances, self.width = list(fmus), width
        index = {id(inst): i for i, inst in enumerate(fmus)}
        self.fmus = (Fmu * len(fmus))()
        for i, inst in enumerate(fmus):
            fmi3 = hasattr(inst.fmu, "slave")
            names = ("fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64") if fmi3 else \
                ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal")
            self.fmus[i] = Fmu(inst.fmu.component, 3 if fmi3 else 2, *_function_address(inst.fmu, names))
        self._keep = []
        self.stages = (Stage * len(plan.stages))()
        for s, stage in enumerate(plan.stages):        # cosim.plan.Stage
            columns = _indices(stage.columns, width)
            sources = _indices(stage.sources, width) if stage.kind == "set" else columns
            self._keep += [columns, sources]
            self.stages[s] = Stage(0 if stage.kind == "get" else 1, index[id(stage.instance)], len(stage.vrs),
                                   ctypes.cast(stage.vrs, ctypes.c_void_p),
                                   columns.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
                                   sources.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
                                   ctypes.cast(stage.buffer, ctypes.c_void_p))

    def fits(self, fmus: list, width: int) -> bool:
        """Whether it was built for these very instances and width."""
        return width == self.width and len(fmus) == len(self.instances) and \
            all(a is b for a, b in zip(fmus, self.instances))


def layout_of(plan: Any, fmus: list, width: int) -> NativeLayout:
    """The plan's NativeLayout for ``fmus`` and ``width``, built at its first run."""
    layout = plan.native_layout
    if layout is None or not layout.fits(fmus, width):
        layout = plan.native_layout = NativeLayout(plan, fmus, width)
    return layout


class NativeLoop:
    """One run's plan as stepper.c's structures (its layout built once per plan)."""

    def __init__(self, lib: Any, plan: Any, fmus: list, times: np.ndarray, data: np.ndarray,
                 check_finite: Callable[[Any, np.ndarray, float], None]):
        self.lib, self.plan, self.fmus, self.times, self.data = lib, plan, fmus, times, data
        self._check_finite = check_finite
        layout = layout_of(plan, fmus, data.shape[1])
        self._layout, self._fmus, self._stages = layout, layout.fmus, layout.stages
        self._spent = (ctypes.c_double * (len(fmus) + 1))()
        self._failure = (ctypes.c_int * 4)()
        self._last = ctypes.c_int()
        self._times = times.ctypes.data_as(ctypes.c_void_p)
        self._data = data.ctypes.data_as(ctypes.c_void_p)

    def steps(self, k0: int, k1: int) -> int | None:
        """Steps k0 .. k1 - 1; None, or the step that failed."""
        code = self.lib.stepper_run(self._fmus, len(self.fmus), self._stages, len(self._stages),
                                    self._times, self._data, self.data.shape[1], k0, k1,
                                    self._spent, self._failure, ctypes.byref(self._last))
        return None if code == 0 else self._last.value

    def raise_failure(self, k: int) -> None:
        """SimulationError for the failure at step ``k``, as the Python loop words it."""
        what, fmu, call, status = self._failure[:4]
        if what == FAILED_NONFINITE:
            self._check_finite(self.plan, self.data[k + 1], self.times[k + 1])
        name, offset = CALLS[call]
        self.fmus[fmu].check_status(status, name, self.times[k + offset])

    def check_logged(self, t: float) -> None:
        """Errors an FMU logged under an ok status (none of ours does), raised as the Python
        loop raises them."""
        for inst in self.fmus:
            inst.check_status(0, "stepping", t)

    def spent(self) -> dict:
        """Seconds per FMU doStep and in the exchanges, as the master's ``spent``."""
        out = {inst.name: self._spent[i] for i, inst in enumerate(self.fmus)}
        out["exchange"] = self._spent[len(self.fmus)]
        return out


def native_loop(plan: Any, fmus: list, times: np.ndarray, data: np.ndarray,
                check_finite: Callable[[Any, np.ndarray, float], None]) -> NativeLoop | None:
    """A NativeLoop for this run, or None where the Python loop must step it; ``check_finite``
    (plan, row, t) raises the master's error for a non-finite row."""
    if os.environ.get("COSIM_PYTHON_LOOP") or any(_logs_errors_under_ok(inst) for inst in fmus):
        return None
    lib = library()
    if lib is None or not data.flags.c_contiguous:
        return None
    return NativeLoop(lib, plan, fmus, times, data, check_finite)


def _logs_errors_under_ok(inst: Any) -> bool:
    """pythonfmu FMUs (needsExecutionTool="true"): their setters cannot return fmi2Error."""
    return bool(getattr(inst.md.coSimulation, "needsExecutionTool", False))
