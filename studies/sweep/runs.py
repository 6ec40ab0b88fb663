"""Running a sweep: plan the variants, take the folder, resume, run the rest, summarise."""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

from cosim.results import RESULT_WRITERS
from cosim.run import check_time_limit
from cosim.system import as_system

from .backends import SweepStopped, _run_dask, _run_local, probe_scheduler
from .outputs import (
    Progress,
    VariantFiles,
    _folder_records,
    finished_record,
    locked_folder,
    other_records,
    record_run,
    remove_partial_files,
    write_summary,
)
from .pool import LocalPool
from .resolve import plan_variants
from .spec import MAX_VARIANTS, RETRIED, VARIANT_TIME_LIMIT, check_workers


def run_sweep(ssp, variants, out_dir, base_set=None, workers=None, executor=None,
              client=None, scheduler=None, progress=True,
              time_limit: float | None = VARIANT_TIME_LIMIT, max_variants: int = MAX_VARIANTS,
              retry_failed: bool = False, result_format: str = "csv", pool: LocalPool | None = None) -> list[dict]:
    """Run every variant and write the output folder (see the module docstring).

    ``base_set``: the parameter set the variants change (default: the archive's default set).
    Execution: ``client`` (a dask.distributed Client) or ``scheduler`` ("tcp://host:port") runs
    on Dask; ``executor`` (any concurrent.futures.Executor) is used as given; otherwise a
    process pool of ``workers`` processes (default: the machine's cores), which exit with the
    sweep process: ``pool``, a :class:`~studies.sweep.pool.LocalPool` the caller started (the
    ``sweep`` command starts it first thing; left running), or one started here before the
    archive is read, so that the workers load it while this process plans. Those workers run
    the variants in chunks and write each one's files themselves (a thread, while the next
    steps); otherwise the results come back and this process writes them. ``time_limit``: wall
    seconds a variant's stepping may take (status timeout past it; None: no limit).
    ``max_variants``: more variants are refused before any is built. ``retry_failed``: a
    resumed sweep runs variants recorded as timeout, error or failed again (by default they
    are kept as recorded). ``result_format``: each variant's signals as
    "csv" (default) or "npz" (cosim.results.write_npz: binary, faster to write and read). SIGINT
    (Ctrl-C) or SIGTERM stops a local sweep: the workers are terminated, finished variants are
    kept (and listed in the summary) and SweepStopped is raised. Returns the summary rows in the
    order of ``variants``; the summary file lists every variant in the folder, from earlier
    sweeps too.
    """
    check_time_limit(time_limit)
    check_workers(workers)
    if isinstance(max_variants, bool) or not isinstance(max_variants, int) or max_variants < 1:
        raise ValueError(f"max_variants={max_variants!r} is invalid: it must be a whole number >= 1")
    if f".{result_format}" not in RESULT_WRITERS:
        raise ValueError(f"result_format={result_format!r} is invalid: choose csv or npz")
    with _pool_for(pool, workers, ssp, executor is None and client is None and scheduler is None) as pool:
        return _plan_and_sweep(ssp, variants, out_dir, base_set, pool, executor, client, scheduler, progress,
                               time_limit, max_variants, retry_failed, result_format)


@contextlib.contextmanager
def _pool_for(pool, workers, ssp, local):
    """The given pool; for a local sweep without one, a pool started and warmed here (closed at
    the end); None for Dask or a given executor."""
    if pool is not None or not local:
        yield pool
        return
    with LocalPool(workers) as own:
        own.warm(os.fspath(ssp))
        yield own


def _plan_and_sweep(ssp, variants, out_dir, base_set, pool, executor, client, scheduler, progress,
                    time_limit, max_variants, retry_failed, result_format) -> list[dict]:
    """Read the archive, plan the variants, take the folder, sweep."""
    ssp = Path(ssp)
    system = as_system(ssp)
    ssp = system.path
    base_set = base_set or system.default_set
    if base_set not in system.parameter_set_names:
        raise ValueError(f"base parameter set {base_set!r} is not in {str(ssp)!r}; known: "
                         f"{', '.join(system.parameter_set_names)}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} is a file")
    preparing = Progress(len(variants), enabled=progress and len(variants) > 1000,
                         label="preparing variants")
    qualified, ids, distinct = plan_variants(system, variants, base_set, max_variants, preparing)
    if (out / "variants").is_dir():
        other_records(out / "variants", set(distinct))      # a file no sweep wrote: refused, nothing written
    if scheduler is not None:
        probe_scheduler(scheduler)                           # no scheduler there: refused, nothing written
    with locked_folder(out):
        return _sweep_in(ssp, system, base_set, ids, distinct, out, pool, executor, client,
                         scheduler, progress, time_limit, retry_failed, f".{result_format}")


def _sweep_in(ssp, system, base_set, ids, distinct, out, pool, executor, client, scheduler,
              progress, time_limit, retry_failed, suffix) -> list[dict]:
    """The sweep in its (locked) folder: resume, run what is left, write the summary."""
    vdir = out / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    remove_partial_files(vdir)
    remove_partial_files(out, "summary")          # a summary a kill cut short
    remove_partial_files(out, "runs")             # and the folder's runs.json
    types = system.parameter_types()
    base = {k: (v if types[k.split(".", 1)[0]].get(k.split(".", 1)[1]) != "Boolean"
                else v.strip().lower() == "true") for k, v in system.set_values(base_set).items()}
    records, todo, previous, found = {}, [], {}, set()
    for vid, values in distinct.items():
        record = finished_record(vdir / f"{vid}.meta.json")
        if record is not None and retry_failed and record.get("status") in RETRIED:
            previous[vid] = record["status"]      # run again; the summary says it was retried
            record = None
        if record is not None:                   # finished before: resume
            records[vid] = record
            found.add(vid)
        else:
            todo.append((vid, values))
    bar = Progress(len(todo), enabled=progress)
    dask = client is not None or scheduler is not None
    payload = ssp.read_bytes() if dask else str(ssp)
    files = VariantFiles(str(vdir), suffix, base, types, previous, record_run(out, system, base_set))

    def finish(vid, record, result, written):
        if record["status"] == "interrupted":     # not finished: a resumed sweep runs it again
            return
        if not written:
            files.write(vid, record, result)
        records[vid] = record
        bar.update()

    try:
        if todo and dask:
            _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit)
        elif todo:
            _run_local(payload, base_set, todo, finish, executor, pool, time_limit, files)
    except SweepStopped as stop:                  # count what the folder kept, not what came back
        kept = sum(finished_record(vdir / f"{vid}.meta.json") is not None for vid in ids)
        raise SweepStopped(f"sweep interrupted ({stop.interrupted}): {kept} of {len(ids)} variants kept "
                           f"({len(found)} of them from before); run it again to resume",
                           interrupted=stop.interrupted) from None
    finally:                                      # also for what finished before a stop
        write_summary(_folder_records(vdir, records, ids), out / "summary.csv")
    return [{**records[vid], "resumed": vid in found} for vid in ids]
