"""The project's worker processes (:class:`LocalPool`: the sweep's own, the fit's): spawned,
dying with their parent; a sweep's started first and warmed up (the project imported, the
archive's FMUs loaded) while the sweep process imports, reads the archive and plans the
variants. Only the standard library here: the
``sweep`` command starts the pool before it imports the rest."""
from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import signal
import sys
import tempfile


def _worker_init(temp_folder=None):
    """In each worker process: die with the sweep process (Linux: the kernel sends SIGKILL when
    the parent exits, however it exits, SIGKILL included); unpack FMUs into the sweep's
    ``temp_folder`` (the pool removes it, also after killing its workers)."""
    if temp_folder is not None:
        os.environ["TMPDIR"] = tempfile.tempdir = temp_folder
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the sweep process's to handle
    if sys.platform.startswith("linux"):
        import ctypes
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:             # the parent died before the line above ran
        os._exit(1)


def _call(module: str, function: str, *args):
    """In a worker: ``module.function(*args)``, the module imported there (this process need
    not have imported it to send the task)."""
    return getattr(importlib.import_module(module), function)(*args)


class LocalPool:
    """``workers`` spawned processes (default: the cores) as a concurrent.futures executor
    (``executor``); :meth:`warm` loads an archive in each while the caller goes on; leaving the
    ``with`` block shuts them down (or kills them: :meth:`terminate`) and removes their
    temporary folder."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.temp_folder = tempfile.mkdtemp(prefix="snake_sweep_workers_")
        self.executor = self._executor()

    def _executor(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_init, initargs=(self.temp_folder,))

    def restart(self, ssp: str) -> None:
        """Fresh workers, loading ``ssp``, for a pool that one dying worker broke (every worker of
        a broken concurrent.futures pool is lost with it)."""
        self.terminate()
        self.executor = self._executor()
        self.warm(ssp)

    def submit(self, module: str, function: str, *args):
        """A future of ``module.function(*args)`` run in a worker."""
        return self.executor.submit(_call, module, function, *args)

    def warm(self, ssp: str) -> None:
        """Start every worker now, each loading ``ssp`` (studies.sweep.backends.warm_up)."""
        for _ in range(self.workers):
            self.submit("studies.sweep.backends", "warm_up", ssp)

    def terminate(self) -> None:
        """Kill the workers now (they may be mid-variant, or half-way through sending a result),
        then close this process's end of the pool's result pipe: a result cut short by the kill
        would leave the pool's manager thread waiting for the rest of it forever, and this
        process hanging at exit (concurrent.futures joins that thread then); with every writer
        closed it reads end-of-file and gives up instead."""
        executor = self.executor
        processes = list((getattr(executor, "_processes", None) or {}).values())
        results = getattr(executor, "_result_queue", None)
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(Exception):
                p.kill()
        for p in processes:
            with contextlib.suppress(Exception):
                p.join(timeout=5)
        with contextlib.suppress(Exception):
            results._writer.close()

    def __enter__(self) -> LocalPool:
        return self

    def close(self) -> None:
        """Shut the workers down (waiting for them) and remove their temporary folder."""
        self.executor.shutdown(cancel_futures=True)
        shutil.rmtree(self.temp_folder, ignore_errors=True)   # what killed workers left

    def __exit__(self, exc_type, *_) -> None:
        if exc_type is not None:            # refused or stopped: do not wait for the workers
            self.terminate()
        self.close()
