"""Where variants run: a local process pool (workers that die with the sweep, Ctrl-C and
SIGTERM stop it) or a Dask cluster (its address probed first)."""
from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import tempfile
import threading

from cosim.master import SimulationError

from .variant import _task, forget_local_archives


def _worker_init(temp_folder=None):
    """In each local worker process: die with the sweep process (Linux: the kernel sends
    SIGKILL when the parent exits, however it exits, SIGKILL included); unpack FMUs into the
    sweep's ``temp_folder`` (the sweep removes it, also after killing its workers)."""
    if temp_folder is not None:
        os.environ["TMPDIR"] = tempfile.tempdir = temp_folder
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the sweep process's to handle
    if sys.platform.startswith("linux"):
        import ctypes
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:             # the parent died before the line above ran
        os._exit(1)


class SweepStopped(SimulationError):
    """A sweep stopped by SIGINT or SIGTERM; finished variants are kept (resume reruns the rest)."""


def _run_local(payload, base_set, todo, finish, executor, workers, time_limit, csv_for):
    """``executor`` as given, or a spawned process pool of ``workers`` (default: cores), whose
    workers write each variant's CSV at ``csv_for(id)`` themselves."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    own = executor is None
    if own:
        temp_folder = tempfile.mkdtemp(prefix="snake_sweep_workers_")
        executor = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1,
                                       mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_worker_init, initargs=(temp_folder,))
    done = 0
    try:
        with _signals_stop():
            futures = {executor.submit(_task, payload, base_set, values, time_limit,
                                       csv_for(vid) if own else None): vid
                       for vid, values in todo}
            for fut in as_completed(futures):
                finish(futures[fut], *fut.result())
                done += 1
    except _Stop as stop:
        if own:
            _terminate(executor)
        raise SweepStopped(f"sweep interrupted ({stop.args[0]}) after {done} of {len(todo)} "
                           "variants; finished ones are kept: run it again to resume",
                           interrupted=stop.args[0]) from None
    finally:
        if own:
            executor.shutdown(cancel_futures=True)
            shutil.rmtree(temp_folder, ignore_errors=True)   # what killed workers left


class _Stop(BaseException):
    """Raised in the main thread by SIGINT / SIGTERM while a local sweep waits."""


@contextlib.contextmanager
def _signals_stop():
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, _frame):
        raise _Stop(signal.Signals(signum).name)
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _terminate(executor):
    """Kill a process pool's workers now (they may be deep in a variant, or half-way through
    sending a result), then close this process's end of the pool's result pipe: a result cut
    short by the kill would leave the pool's manager thread waiting for the rest of it forever,
    and this process hanging at exit (concurrent.futures joins that thread then); with every
    writer closed it reads end-of-file and gives up instead."""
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


SCHEDULER_TIMEOUT = 10.0   # s to reach a Dask scheduler


def probe_scheduler(address, timeout=SCHEDULER_TIMEOUT):
    """For tcp:// addresses: something must listen there and greet first, as a Dask scheduler
    does (it writes its handshake on every new connection). dask's Client waits for ever on a
    server that accepts and says nothing, whatever its timeout; this probe does not."""
    import socket
    from urllib.parse import urlsplit
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp" or parts.port is None:
        return
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            greeting = sock.recv(1)
    except OSError as exc:
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         f"({exc.strerror or type(exc).__name__})") from None
    if not greeting:
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         "(the connection was closed)")


def connect_scheduler(address, timeout=SCHEDULER_TIMEOUT):
    """A dask.distributed Client of ``address``, or ValueError naming it within ``timeout``
    (or saying that Dask is not installed: it is the extra ``snake-cosim[dask]``)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ValueError(f"scheduler {address!r}: Dask is not installed here "
                         "(pip install 'snake-cosim[dask]'; make test installs it)") from None
    probe_scheduler(address, timeout)
    try:
        return Client(address, timeout=timeout)
    except Exception as exc:            # OSError, TimeoutError, a protocol error ...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         f"({reason[:200]})") from None


def _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit):
    from dask.distributed import as_completed
    own = client is None
    if own:
        client = connect_scheduler(scheduler)
    try:
        data = client.scatter(payload, broadcast=True)
        futures = {client.submit(_task, data, base_set, values, time_limit, pure=False): vid
                   for vid, values in todo}
        for fut in as_completed(futures):
            finish(futures[fut], *fut.result())
    finally:
        with contextlib.suppress(Exception):   # the workers' copies of the archive
            client.run(forget_local_archives)
        if own:
            client.close()
