"""The stepping loop of the project master: exchange at t_0, then at each step every FMU's doStep
and the exchange at t_k (:func:`step_loop`), in Python or, for native FMUs, in C
(:mod:`cosim.stepper`, the same plan CHUNK steps at a time). Both loops stop the same way on a
signal, past a deadline or on an FMU's failure, with the words of :func:`stopped` and the
FMU's (:meth:`FmuInstance.check_status`)."""
from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Iterator

import numpy as np

from .instance import SimulationError
from .plan import Plan, check_finite, exchange
from .results import structured
from .stepper import CHUNK as STEP_CHUNK
from .stepper import native_loop


def stopped(stop: list | None, t: float) -> SimulationError:
    """Why a run stopped at ``t`` between steps: a signal (``stop[0]``, its name) or the
    wall-time limit."""
    if stop and stop[0]:
        return SimulationError(f"interrupted ({stop[0]}) at t={t:.6g}", None, t, interrupted=stop[0])
    return SimulationError(f"wall-time limit reached at t={t:.6g}", None, t, timed_out=True)


@contextlib.contextmanager
def interruptible() -> Iterator[list]:
    """While a run steps (in the main thread): SIGINT (Ctrl-C) and SIGTERM only set a flag that
    the loop checks between steps, so no KeyboardInterrupt is raised inside an FMU's Python
    callback (pythonfmu would turn it into fmi2Fatal). Yields a list: [signal name or None]."""
    flag: list[str | None] = [None]
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def request(signum, _frame):
        flag[0] = signal.Signals(signum).name
    previous = {s: signal.signal(s, request) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def step_loop(plan: Plan, fmus: list, times: np.ndarray, data: np.ndarray, spent: dict,
              initial: Plan | None = None, stop: list | None = None,
              deadline: float | None = None) -> int:
    """Exchange at t_0 (with ``initial``, default ``plan``), then step every FMU and exchange at
    each t_k; ``spent`` collects the wall seconds per FMU doStep and for the exchanges. Returns
    the last row written. A failure raises SimulationError with ``partial`` = the rows computed
    so far; so do a signal (``stop``) and passing ``deadline`` (a time.perf_counter value)."""
    clock = time.perf_counter
    deadline = math.inf if deadline is None else deadline
    k = 0
    try:
        exchange(initial or plan, data[0], times[0])
        native = native_loop(plan, fmus, times, data, check_finite)
        if native is not None:             # the same loop in C (cosim.stepper)
            try:
                return _native_steps(native, times, spent, stop, deadline)
            except _Failed as failed:
                k = failed.step
                raise failed.error from None
        for k in range(len(times) - 1):
            t, dt = times[k], times[k + 1] - times[k]
            for inst in fmus:
                t0 = clock()
                inst.check_status(inst.do_step_raw(inst.fmu.component, t, dt, 1), "fmi2DoStep", t)
                spent[inst.name] += clock() - t0
            t0 = clock()
            exchange(plan, data[k + 1], times[k + 1])
            spent["exchange"] += clock() - t0
            check_finite(plan, data[k + 1], times[k + 1])
            if ((stop and stop[0]) or t0 > deadline) and k + 2 < len(times):
                k += 1                     # (a run that has taken its last step is finished)
                raise stopped(stop, times[k])
    except SimulationError as exc:
        exc.partial = structured(data[:k + 1], plan.columns)
        raise
    return k + 1


class _Failed(Exception):
    """A SimulationError at step ``step`` of the C loop (for the rows it keeps)."""

    def __init__(self, error: SimulationError, step: int):
        super().__init__(str(error))
        self.error, self.step = error, step


def _native_steps(native, times: np.ndarray, spent: dict, stop: list | None, deadline: float) -> int:
    """step_loop's steps by the C loop, CHUNK at a time, the signals and the deadline checked
    between chunks; a failure is raised as the Python loop raises it."""
    n = len(times) - 1
    try:
        for k0 in range(0, n, STEP_CHUNK):
            k1 = min(k0 + STEP_CHUNK, n)
            failed = native.steps(k0, k1)
            if failed is not None:
                try:
                    native.raise_failure(failed)
                except SimulationError as exc:
                    raise _Failed(exc, failed) from None
            try:
                native.check_logged(times[k1])
            except SimulationError as exc:
                raise _Failed(exc, k1) from None
            if k1 < n and ((stop and stop[0]) or time.perf_counter() > deadline):
                raise _Failed(stopped(stop, times[k1]), k1)
    finally:
        for key, seconds in native.spent().items():
            spent[key] += seconds
    return n
