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
workers (:mod:`.pool`, started first and loading the archive while the sweep plans) run chunks
of variants, about CHUNK_SECONDS of them each (:func:`.backends.chunk_size`), and write each
variant's files themselves, by a thread while the next variant steps: SSV, result, then the
record, which marks the variant finished (:class:`.outputs.VariantFiles`).

The package, one job a module: :mod:`.spec` (grids and sweep files), :mod:`.resolve` (names,
ids, parameter sets), :mod:`.variant` (one variant, the worker's entry point), :mod:`.pool` (the
sweep's own worker processes), :mod:`.backends` (chunks on them, a given executor, Dask),
:mod:`.outputs` (folder, lock, a variant's files and their writer thread, progress, summary), :mod:`.runs`
(:func:`run_sweep`) and :mod:`.cli` (the ``sweep`` command).
"""
import importlib

#: what the package exports, by the module that defines it (imported when first asked for: the
#: ``sweep`` command starts its worker processes before it imports the rest)
_EXPORTS = {
    "backends": ("SCHEDULER_TIMEOUT", "SweepStopped", "connect_scheduler", "probe_scheduler"),
    "cli": ("create_command_parser",),
    "outputs": ("Progress", "locked_folder", "remove_partial_files", "write_summary"),
    "pool": ("LocalPool",),
    "resolve": ("plan_variants", "variant_id", "variant_ssv"),
    "runs": ("run_sweep",),
    "spec": ("MAX_VARIANTS", "RETRIED", "VARIANT_TIME_LIMIT", "check_count", "grid", "parse_grid",
             "read_text_file", "read_variants_file"),
    "variant": ("SUMMARY_METRICS", "forget_local_archives", "run_variant", "summary_metrics"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
