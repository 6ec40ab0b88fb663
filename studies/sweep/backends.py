"""Where variants run: the sweep's own process pool (:mod:`.pool`; chunks of variants whose
files the workers write, Ctrl-C and SIGTERM stop it), a given executor, or a Dask cluster (its
address probed first)."""
from __future__ import annotations

import collections
import contextlib
import signal
import threading
from pathlib import Path

from cosim.master import SimulationError

from .outputs import finished_record
from .variant import _task, died_record, forget_local_archives, run_variant


class SweepStopped(SimulationError):
    """A sweep stopped by SIGINT or SIGTERM; finished variants are kept (resume reruns the rest)."""


#: a chunk of variants that one of the sweep's own workers runs in one task takes about this
#: long (once the variants' wall time is known; the first chunks hold one variant): long enough
#: that the cost of a task is spread thin, short enough for the progress line and the balance
#: of the last chunks; MAX_CHUNK variants at most
CHUNK_SECONDS, MAX_CHUNK = 0.25, 64


def chunk_size(walls: list, waiting: int, workers: int) -> int:
    """Variants in the next chunk: CHUNK_SECONDS over the median wall time of the last variants
    (``walls``; none yet: 1), at most MAX_CHUNK and at most a share of what is ``waiting`` that
    leaves every worker two more chunks."""
    if not walls:
        return 1
    recent = sorted(walls[-32:])
    per_variant = max(recent[len(recent) // 2], 1e-6)
    return max(1, min(int(CHUNK_SECONDS / per_variant), MAX_CHUNK, waiting // (2 * workers)))


def _chunk(payload, base_set, chunk, time_limit, files):
    """Worker entry point of the sweep's own pool: the variants of ``chunk`` [(id, values)] one
    after the other, each finished one's files written by a thread (files.write, the record
    last) while the next one steps; [(id, record)] once every file of the chunk is written."""
    from .outputs import BackgroundWriter
    records = []
    with BackgroundWriter(files.write) as writer:
        for vid, values in chunk:
            record, result = run_variant(payload, base_set, values, time_limit)
            if record["status"] != "interrupted":     # not finished: a resumed sweep runs it again
                writer.put(vid, record, result, nbytes=0 if result is None else result.nbytes)
            records.append((vid, record))
    return records


def warm_up(ssp: str) -> None:
    """In a worker of the sweep's own pool, before its first variant: one step of ``ssp`` run as
    a variant is (the project imported, the archive's FMUs loaded and kept, the exchange plan
    and the C loop's layout built), so that the first variant costs what the others do. What
    fails here is left for the first variant to report."""
    from cosim.system import cached_system
    with contextlib.suppress(Exception):
        experiment = cached_system(ssp).experiment
        run_variant(ssp, None, {"stop_time": experiment.start_time + experiment.step_size})


def _run_local(payload, base_set, todo, finish, executor, pool, time_limit, files):
    """``executor`` as given (one task a variant, the caller writes its files), or the sweep's
    own ``pool`` (a LocalPool) running chunks whose files the workers write (``files``: a
    VariantFiles); ``finish(id, record, result, written)`` for every variant."""
    done = [0]
    try:
        with _signals_stop():
            if executor is None:
                _run_chunks(pool, payload, base_set, todo, finish, time_limit, files, done)
            else:
                _run_each(executor, payload, base_set, todo, finish, time_limit, done)
    except _Stop as stop:
        if executor is None:
            pool.terminate()
        raise SweepStopped(f"sweep interrupted ({stop.args[0]}) after {done[0]} of {len(todo)} "
                           "variants; finished ones are kept: run it again to resume",
                           interrupted=stop.args[0]) from None


def _run_each(executor, payload, base_set, todo, finish, time_limit, done):
    """One task a variant on a given executor; the results come back and ``finish`` writes them."""
    from concurrent.futures import as_completed
    futures = {executor.submit(_task, payload, base_set, values, time_limit): vid for vid, values in todo}
    for fut in as_completed(futures):
        finish(futures[fut], *fut.result(), written=False)
        done[0] += 1


def _run_chunks(pool, payload, base_set, todo, finish, time_limit, files, done):
    """Chunks (chunk_size) on the sweep's own pool, two in flight a worker so that none waits
    for this process; each chunk's records come back once its files are written.

    A worker that dies (killed by the system, e.g. out of memory, or crashed by an FMU) breaks
    the whole pool: the pool restarts, what the lost chunks had finished is taken from their
    records in the folder, and every other variant of them is a suspect. Suspects run again
    one at a time, alone on the fresh pool: one that kills its worker again, alone, is recorded
    failed with the cause, and the sweep goes on."""
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool
    waiting, suspects, running, walls = collections.deque(todo), collections.deque(), {}, []
    alone = None                                   # the suspect running alone, if one is
    while waiting or suspects or running:
        if suspects and not running:               # alone on the pool: its death is its own
            alone = suspects.popleft()
            running[_submit(pool, payload, base_set, [alone], time_limit, files)] = [alone]
        while waiting and not suspects and alone is None and len(running) < 2 * pool.workers:
            size = min(chunk_size(walls, len(waiting), pool.workers), len(waiting))
            chunk = [waiting.popleft() for _ in range(size)]
            running[_submit(pool, payload, base_set, chunk, time_limit, files)] = chunk
        finished, _ = wait(running, return_when=FIRST_COMPLETED)
        broken = False
        for fut in finished:
            chunk = running.pop(fut)
            try:
                records = fut.result()
            except BrokenProcessPool:
                running[fut] = chunk               # lost with the others still in flight
                broken = True
                continue
            for vid, record in records:
                finish(vid, record, None, written=True)
                walls.append(record["wall_s"])
                done[0] += 1
        if alone is not None and not any(alone in chunk for chunk in running.values()):
            alone = None                           # it finished: the pool runs chunks again
        if broken:
            lost = [item for chunk in running.values() for item in chunk]
            running.clear()
            pool.restart(payload)
            _sort_lost(lost, alone, base_set, finish, files, done, suspects)
            alone = None


def _sort_lost(lost, alone, base_set, finish, files, done, suspects) -> None:
    """After a worker died: each variant of the lost chunks is finished from its record where
    its worker wrote one, recorded failed where it ran ``alone`` (its second death), else a
    suspect to run again alone."""
    for vid, values in lost:
        record = finished_record(Path(files.folder) / f"{vid}.meta.json")
        if record is not None:                     # written before its worker died
            finish(vid, record, None, written=True)
            done[0] += 1
        elif alone is not None and vid == alone[0]:
            finish(vid, died_record(values, base_set), None, written=False)
            done[0] += 1
        else:
            suspects.append((vid, values))


def _submit(pool, payload, base_set, chunk, time_limit, files):
    return pool.submit("studies.sweep.backends", "_chunk", payload, base_set, chunk, time_limit, files)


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
            finish(futures[fut], *fut.result(), written=False)
    finally:
        with contextlib.suppress(Exception):   # the workers' copies of the archive
            client.run(forget_local_archives)
        if own:
            client.close()
