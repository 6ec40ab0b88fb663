"""Running a sweep: plan the variants, take the folder, resume, run the rest, summarise."""
from __future__ import annotations

import json
from pathlib import Path

from cosim.results import RESULT_WRITERS, write_result
from cosim.run import check_time_limit
from cosim.system import as_system
from fmu_framework.atomic import write_bytes, write_text

from .backends import _run_dask, _run_local
from .outputs import RETRIED, Progress, _earlier, _folder_records, locked_folder, remove_partial_files, write_summary
from .resolve import plan_variants, variant_ssv
from .spec import MAX_VARIANTS, check_workers
from .variant import VARIANT_TIME_LIMIT


def run_sweep(ssp, variants, out_dir, base_set=None, workers=None, executor=None,
              client=None, scheduler=None, progress=True,
              time_limit: float | None = VARIANT_TIME_LIMIT, max_variants: int = MAX_VARIANTS,
              retry_failed: bool = False, result_format: str = "csv") -> list[dict]:
    """Run every variant and write the output folder (see the module docstring).

    ``base_set``: the parameter set the variants change (default: the archive's default set).
    Execution: ``client`` (a dask.distributed Client) or ``scheduler`` ("tcp://host:port") runs
    on Dask; ``executor`` (any concurrent.futures.Executor) is used as given; otherwise a
    process pool of ``workers`` processes (default: the machine's cores), which exit with the
    sweep process. ``time_limit``: wall seconds a variant's stepping may take (status timeout
    past it; None: no limit). ``max_variants``: more variants are refused before any is
    built. ``retry_failed``: a resumed sweep runs variants recorded as timeout, error or failed
    again (by default they are kept as recorded). ``result_format``: each variant's signals as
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
    with locked_folder(out):
        return _sweep_in(ssp, system, base_set, ids, distinct, out, workers, executor, client,
                         scheduler, progress, time_limit, retry_failed, f".{result_format}")


def _sweep_in(ssp, system, base_set, ids, distinct, out, workers, executor, client, scheduler,
              progress, time_limit, retry_failed, suffix) -> list[dict]:
    """The sweep in its (locked) folder: resume, run what is left, write the summary."""
    vdir = out / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    remove_partial_files(vdir)
    types = system.parameter_types()
    base = {k: (v if types[k.split(".", 1)[0]].get(k.split(".", 1)[1]) != "Boolean"
                else v.strip().lower() == "true") for k, v in system.set_values(base_set).items()}
    records, todo, previous = {}, [], {}
    for vid, values in distinct.items():
        record = _earlier(vdir / f"{vid}.meta.json")
        if record is not None and retry_failed and record.get("status") in RETRIED:
            previous[vid] = record["status"]      # run again; the summary says it was retried
            record = None
        if record is not None:                   # finished before: resume
            records[vid] = record
        else:
            todo.append((vid, values))
    bar = Progress(len(todo), enabled=progress)
    dask = client is not None or scheduler is not None
    payload = ssp.read_bytes() if dask else str(ssp)

    def finish(vid, record, result):
        if record["status"] == "interrupted":     # not finished: a resumed sweep runs it again
            return
        record["id"] = vid
        if vid in previous:
            record["retried_after"] = previous[vid]
        write_bytes(vdir / f"{vid}.ssv", variant_ssv(f"variant_{vid}", base, record["values"], types))
        if result is not None and len(result):
            write_result(result, vdir / f"{vid}{suffix}")
        write_text(vdir / f"{vid}.meta.json", lambda f: json.dump(record, f, indent=1, default=float))
        records[vid] = record
        bar.update()

    try:
        if todo and dask:
            _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit)
        elif todo:
            _run_local(payload, base_set, todo, finish, executor, workers, time_limit,
                       csv_for=lambda vid: str(vdir / f"{vid}{suffix}"))
    finally:                                      # also for what finished before a stop
        write_summary(_folder_records(vdir, records, ids), out / "summary.csv")
    return [records[vid] for vid in ids]
