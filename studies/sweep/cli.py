"""``sweep``: the command line over :func:`~studies.sweep.runs.run_sweep`."""
from __future__ import annotations

import contextlib
from pathlib import Path

from ..options import AppendOnce, positive_int, positive_number
from .pool import LocalPool
from .spec import MAX_VARIANTS, RETRIED, VARIANT_TIME_LIMIT, grid, parse_grid, read_variants_file


def create_command_parser(parser):
    """``sweep``: many variants of an SSP, in local processes or on Dask."""
    parser.add_argument("ssp", help="SSP archive whose variants to run (build/system.ssp, "
                                    "build/path_following.ssp)")
    parser.add_argument("--grid", action=AppendOnce, default=[], metavar="NAME=START:STOP:NUM",
                        help="a grid axis (or NAME=v1,v2,...); axes combine as a Cartesian product")
    parser.add_argument("--file", default=None,
                        help="variants from a CSV (UTF-8; header = names, a cell per column, empty: "
                             "the base set's value) or TOML file ([[variant]] tables)")
    parser.add_argument("--set", dest="base_set", default=None,
                        help="base parameter set of the archive (default: its default set, the "
                             "one SystemStructure.ssd binds)")
    parser.add_argument("--stop", type=positive_number, default=None,
                        help="stop time [s] of every variant that does not set its own "
                             "(a file's stop_time column or key wins); default: the SSD's")
    parser.add_argument("--step", type=positive_number, default=None,
                        help="communication step [s] of every variant that does not set its own "
                             "(a file's step_size wins); default: the SSD's")
    parser.add_argument("--out", default="build/sweep",
                        help="output folder; an existing one is resumed, and its summary lists "
                             "every variant in it (default build/sweep)")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    parser.add_argument("--time-limit", type=positive_number, default=VARIANT_TIME_LIMIT, metavar="SECONDS",
                        help="wall-time limit of one variant; past it the variant stops with "
                             f"status timeout (default {VARIANT_TIME_LIMIT:g})")
    parser.add_argument("--max-variants", type=positive_int, default=MAX_VARIANTS, metavar="N",
                        help=f"refuse a sweep of more variants (default {MAX_VARIANTS})")
    parser.add_argument("--retry-failed", action="store_true",
                        help="on resume, run variants recorded as timeout, error or failed again")
    parser.add_argument("--format", dest="result_format", choices=("csv", "npz"), default="csv",
                        help="each variant's signals as CSV (default) or as NumPy .npz (binary: "
                             "faster to write and to read, cosim.results.read_result)")
    parser.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    parser.set_defaults(execute=_execute)


def _sweep(args, variants) -> list[dict]:
    """run_sweep, with a local sweep's pool started and warmed up (studies.sweep.pool)."""
    from .runs import run_sweep
    return run_sweep(args.ssp, variants, args.out, base_set=args.base_set, workers=args.workers,
                     scheduler=args.scheduler, progress=not args.no_progress,
                     time_limit=args.time_limit, max_variants=args.max_variants,
                     retry_failed=args.retry_failed, result_format=args.result_format, pool=args.pool)


def _execute(args):
    """The sweep; a local one's worker processes started first thing, loading the archive
    while this process imports the rest of the project (studies.sweep.runs and what it needs:
    a few tenths of a second), reads the variants and plans them."""
    with contextlib.ExitStack() as stack:
        args.pool = None
        if args.scheduler is None:
            args.pool = stack.enter_context(LocalPool(args.workers))
            args.pool.warm(args.ssp)
        _report(args, _sweep(args, _variants(args)))


def _variants(args) -> list[dict]:
    """The variants of --grid and --file, with --stop and --step where they set none."""
    variants = grid([parse_grid(g, args.max_variants) for g in args.grid], args.max_variants) \
        if args.grid else []
    if args.file:
        variants += read_variants_file(args.file)
    if not variants:
        raise ValueError("no variants: give --grid NAME=START:STOP:NUM and/or --file")
    for v in variants:
        if args.stop is not None:
            v.setdefault("stop_time", args.stop)
        if args.step is not None:
            v.setdefault("step_size", args.step)
    return variants


def _report(args, rows) -> None:
    """The sweep's one line: its variants, the failed ones, the ones found done before (not run
    again); a sweep in which no variant succeeded is an error (exit 2), the summary written."""
    bad = sum(r["status"] != "ok" for r in rows)
    kept = sum(r["status"] in RETRIED for r in rows) if not args.retry_failed else 0
    resumed = sum(bool(r.get("resumed")) for r in rows)
    summary = Path(args.out) / "summary.csv"
    found = f"; {resumed} found done in the folder, not run again" if resumed else ""
    if rows and bad == len(rows):
        raise ValueError(f"no variant succeeded: all {len(rows)} failed or timed out; their causes are in {summary}"
                         + found + ("; --retry-failed runs them again" if kept else ""))
    print(f"{len(rows)} variants, {bad} failed; summary: {summary}" + found
          + (f" ({kept} not ok: --retry-failed runs them again)" if kept else ""))
