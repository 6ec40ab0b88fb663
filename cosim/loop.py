"""The stepping loop of the project master: exchange at t_0, then at each step every FMU's doStep
and the exchange at t_k (:func:`step_loop`), in Python or, for native FMUs, in C
(:mod:`cosim.stepper`, the same plan some steps a call: :func:`next_chunk`). Both loops stop the same way on a
signal, past a deadline or on an FMU's failure, with the words of :func:`stopped` and the
FMU's (:meth:`FmuInstance.check_status`)."""
from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np

from .instance import SimulationError
from .plan import Plan, check_finite, exchange
from .results import structured
from .stepper import CALL_SECONDS, native_loop
from .stepper import CHUNK as STEP_CHUNK

#: the Python loop tells ``progress`` the time reached every this many steps
PROGRESS_STEPS = 200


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
              deadline: float | None = None, progress: Callable[[float], None] | None = None) -> int:
    """Exchange at t_0 (with ``initial``, default ``plan``), then step every FMU and exchange at
    each t_k; ``spent`` collects the wall seconds per FMU doStep and for the exchanges. Returns
    the last row written. A failure raises SimulationError with ``partial`` = the rows computed
    so far; so do a signal (``stop``) and passing ``deadline`` (a time.perf_counter value).
    ``progress(t)`` is told the time reached, every PROGRESS_STEPS steps (the C loop: after each
    of its calls)."""
    clock = time.perf_counter
    deadline = math.inf if deadline is None else deadline
    k = 0
    try:
        exchange(initial or plan, data[0], times[0])
        native = native_loop(plan, fmus, times, data, check_finite)
        if native is not None:             # the same loop in C (cosim.stepper)
            try:
                return _native_steps(native, times, spent, stop, deadline, progress)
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
            if progress is not None and k % PROGRESS_STEPS == 0:
                progress(float(times[k + 1]))
            if ((stop and stop[0]) or t0 > deadline) and k + 2 < len(times):
                k += 1                     # (a run that has taken its last step is finished)
                raise stopped(stop, times[k])
        if progress is not None:
            progress(float(times[-1]))
    except SimulationError as exc:
        exc.partial = structured(data[:k + 1], plan.columns)
        raise
    return k + 1


class _Failed(Exception):
    """A SimulationError at step ``step`` of the C loop (for the rows it keeps)."""

    def __init__(self, error: SimulationError, step: int):
        super().__init__(str(error))
        self.error, self.step = error, step


def next_chunk(size: int, seconds: float) -> int:
    """Steps of the C loop's next call after ``size`` steps took ``seconds``: about CALL_SECONDS
    of stepping (at most ten times the last size), so that a signal or the deadline is seen
    within that, and the loop returns to Python (and takes the GIL, which another thread of the
    process may hold, e.g. a sweep worker's file writer) only as often."""
    return max(1, min(int(size * CALL_SECONDS / max(seconds, 1e-9)), 10 * size))


def _native_steps(native, times: np.ndarray, spent: dict, stop: list | None, deadline: float,
                  progress: Callable[[float], None] | None = None) -> int:
    """step_loop's steps by the C loop, STEP_CHUNK in the first call and then next_chunk's,
    the signals and the deadline checked between calls; a failure is raised as the Python loop
    raises it."""
    n = len(times) - 1
    k0, size = 0, STEP_CHUNK
    try:
        while k0 < n:
            k1 = min(k0 + size, n)
            t0 = time.perf_counter()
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
            now = time.perf_counter()
            if k1 < n and ((stop and stop[0]) or now > deadline):
                raise _Failed(stopped(stop, times[k1]), k1)
            size, k0 = next_chunk(k1 - k0, now - t0), k1
            if progress is not None:
                progress(float(times[k1]))
    finally:
        for key, seconds in native.spent().items():
            spent[key] += seconds
    return n
