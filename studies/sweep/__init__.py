"""Scripted variant runs of an SSP archive: grids, files or Python lists of variants, run in
parallel worker processes here or on a Dask cluster, each written as an SSP parameter set.

A **variant** is a mapping ``"component.parameter" -> value`` (any FMU parameter; a plant
parameter without index, e.g. ``plant.c_n``, means every link), plus optionally ``step_size``
and ``stop_time``. A bare parameter name (``alpha``) is accepted when exactly one component has
it. Every variant is applied on top of a base parameter set of the archive (default: its
default set). A value the run would not use (``v_ref`` where the guidance gives the set-points)
is refused, and so is a sweep of more than ``max_variants`` (counted before anything is built).

Output folder::

    summary.csv                 one row per variant in the folder (this sweep's first, then
                                earlier ones): id, base set, values, status, reason, metrics,
                                wall time
    variants/<id>.ssv           the variant as an SSP parameter set: the base set merged with
                                the variant, names "component.variable" (bind it at system
                                level to re-run the variant in any SSP tool)
    variants/<id>.csv           all signals (ssp.master CSV, with <id>.meta.json: parameters,
                                package versions, wall time, status, failure reason); with
                                result_format="npz" (--format npz) <id>.npz instead

A variant's id covers the archive's content, the base set and the values: a sweep resumed after
the archive was rebuilt runs its variants anew. Runs are isolated: a diverging or failing
variant is recorded with its reason and the sweep goes on; an interrupted sweep resumes,
skipping variants whose record is already written (``retry_failed`` runs timeout, error and
failed ones again); every file is written atomically, and the temporary files of a killed sweep
are removed on resume. One sweep at a time holds a folder (``.sweep.lock``). Workers get the SSP
as bytes, so a Dask cluster needs no shared file system (their copies are removed when the sweep
ends); its results come back to the caller, which writes the files. The sweep's own local
worker processes write their variants' CSVs themselves (in parallel); the caller writes the
rest.

The package, one job a module: :mod:`.spec` (grids and sweep files), :mod:`.resolve` (names,
ids, parameter sets), :mod:`.variant` (one variant, the worker's entry point), :mod:`.backends`
(process pool, Dask), :mod:`.outputs` (folder, lock, progress, summary), :mod:`.runs`
(:func:`run_sweep`) and :mod:`.cli` (the ``sweep`` command).
"""
from .backends import SCHEDULER_TIMEOUT, SweepStopped, connect_scheduler, probe_scheduler
from .cli import create_command_parser
from .outputs import RETRIED, Progress, locked_folder, remove_partial_files, write_summary
from .resolve import plan_variants, variant_id, variant_ssv
from .runs import run_sweep
from .spec import MAX_VARIANTS, check_count, grid, parse_grid, read_text_file, read_variants_file
from .variant import SUMMARY_METRICS, VARIANT_TIME_LIMIT, forget_local_archives, run_variant, summary_metrics

__all__ = ["MAX_VARIANTS", "RETRIED", "SCHEDULER_TIMEOUT", "SUMMARY_METRICS", "VARIANT_TIME_LIMIT",
           "Progress", "SweepStopped", "check_count", "connect_scheduler", "create_command_parser",
           "forget_local_archives", "grid", "locked_folder", "parse_grid", "plan_variants",
           "probe_scheduler", "read_text_file", "read_variants_file", "remove_partial_files",
           "run_sweep", "run_variant", "summary_metrics", "variant_id", "variant_ssv", "write_summary"]
