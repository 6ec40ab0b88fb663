"""Benchmark of the co-simulation (``make bench``, ``snake-cosim bench``): warm-up, repeats,
medians; printed as tables and as JSON. A package: ``common`` (statistics, fresh interpreters,
the light builds), ``routes`` (the ways a closed loop runs), ``grounds`` (the plant's costs),
``sweeps``, ``report`` (the tables), ``targets.json`` (the targets, as data).

What is measured, in one run (closed loop, 20 s, default step unless said):

* the same system three ways through the project master: the shipped build (plant and
  controller steps by their compiled kernels), the numpy fallback build (``kernel="numpy"``),
  and the do-nothing twins (fmu_framework.null: same variables, no model), the floor of
  pythonfmu FMUs under this master;
* per communication step: plant doStep, controller doStep, the exchanges, set-up share; the
  controller's doStep plus its get/set against its twin's;
* the in-process numpy model and controller without FMUs (same RK4, same step, same sampling);
* set-up of a run: the first in a process, and later ones (the FMUs kept loaded, reset);
* the whole ``fmpy simulate build/system.ssp`` command, and its start-up (a one-step run);
* sweeps: variants per minute with 1 and 2 workers, and the per-variant overhead outside
  stepping;
* scaling with the number of links n; the ground laws' costs in numpy and in the kernel;
* peak resident memory of one run (a fresh process), accuracy against a 1 ms step;
* the contact-aware loop among pegs (obstacle_aided.ssp), the plant's step among its pegs by
  contact search (grid, scan, search alone, none), and the paper's closed loop of this
  build against the build before the contact sensing (``obstacles``);
* a fit of three parameters from a 20 s record, on one core and with two workers (``fit``);
* the batch runner and a 500-variant sweep against the stepping of one variant (``batch``).

No timing is asserted anywhere in the tests: machines here are shared and noisy, so this
script reports medians and min/max, and ratios measured in the same session.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from ssp import wiring

from .batch import batch_rows
from .common import in_subprocess, light_build, machine, shipped_kernels, stats, write_json
from .fit import fit_times
from .grounds import ground_costs, integrator_costs, model_costs, scaling
from .obstacles import contact_loop, contact_search_cost, sensing_cost
from .report import derived, format_report
from .routes import (
    accuracy,
    cli_start,
    component_costs,
    fmpy_cli_run,
    in_process_baseline,
    master_run,
    merged,
    native_routes,
    peak_rss_mb,
    setup_times,
)
from .sweeps import sweep_overhead, sweep_throughput


def run_all(ssp, quick=False, python_ssp=None):
    """Every measurement of ``make bench`` on the archive ``ssp`` (``quick``: fewer repeats);
    with ``python_ssp`` (the pythonfmu flavour's archive, build/pythonfmu/system.ssp) the
    native routes against it too (:func:`native_routes`). The "kernel build" of the first
    tables is ``ssp``'s FMUs, whichever flavour it carries."""
    repeats, rounds = (2, 2) if quick else (3, 3)
    result = {"machine": machine(), "step_size": wiring.STEP_SIZE, "stop_time": wiring.STOP_TIME,
              "kernels": shipped_kernels(ssp)}
    with tempfile.TemporaryDirectory() as tmp:
        numpy_ssp = light_build(Path(tmp) / "numpy", kernel="numpy")
        null_ssp = light_build(Path(tmp) / "null", null=True)
        builds = {"null pair": null_ssp, "numpy build": numpy_ssp, "kernel build": ssp}
        # one fresh process per build: FMUs of one identifier share their Python module names
        # in a process (pythonfmu imports the slave script by name), so the do-nothing twins
        # and the real FMUs must not meet
        # and rounds interleaved, so that a slow spell of the shared machine hits all alike
        runs = {name: [] for name in [*builds, "baseline"]}
        parts = {name: [] for name in builds}
        for _ in range(rounds):
            for name, path in builds.items():
                runs[name].append(in_subprocess(master_run, str(path), repeats=repeats))
                parts[name].append(in_subprocess(component_costs, str(path), repeats=repeats))
            runs["baseline"].append(in_subprocess(in_process_baseline, repeats=repeats))
        result["builds"] = {name: merged(runs[name]) for name in builds}
        walls = [w for r in runs["baseline"] for w in r["walls"]]
        result["baseline"] = {"wall_s": stats(walls),
                              "rtf": stats([wiring.STOP_TIME / w for w in walls])}
        result["components"] = {name: {comp: stats([x for r in parts[name] for x in r[comp]["samples"]])
                                       for comp in parts[name][0]} for name in builds}
    result["setup"] = setup_times(ssp)
    result["fmpy_simulate"] = fmpy_cli_run(ssp, repeats=3 if quick else 7)
    result["cli"] = cli_start(ssp, repeats=3 if quick else 7)
    result["model"] = model_costs()
    result["accuracy"] = accuracy(ssp)
    result["peak_rss_mb"] = peak_rss_mb(ssp)
    result["sweep_variants_per_minute"] = sweep_throughput(ssp, n_variants=6 if quick else 12)
    result["sweep_overhead"] = sweep_overhead(ssp, n_variants=4 if quick else 8)
    result["scaling"] = scaling(links=(6, 12) if quick else (6, 12, 24, 48),
                                repeats=2 if quick else 3)
    result["ground"] = ground_costs(repeats=3)
    if python_ssp is not None:
        result["native"] = native_routes(ssp, python_ssp, rounds=2 if quick else 3, quick=quick)
    result["integrators"] = integrator_costs(ssp, repeats=2 if quick else 3)
    obstacle_ssp = Path(ssp).with_name("obstacle_aided.ssp")
    if obstacle_ssp.exists():
        result["contact_loop"] = contact_loop(obstacle_ssp, rounds=2 if quick else 3)
        result["contact_search"] = contact_search_cost(obstacle_ssp, repeats=3 if quick else 7)
    result["sensing_cost"] = sensing_cost(ssp, rounds=2 if quick else 4)
    result["fit"] = fit_times(ssp, repeats=1 if quick else 3)
    result["batch"] = batch_rows(ssp, rounds=1 if quick else 2)
    result["derived"] = derived(result)
    return result


def create_command_parser(parser):
    """``bench``: the benchmark table (Markdown) on stdout, the numbers as JSON."""
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--json", default="build/bench.json",
                        help="where the JSON goes (default build/bench.json)")
    parser.add_argument("--pythonfmu-ssp", default="build/pythonfmu/system.ssp",
                        help="the pythonfmu flavour's archive the native routes are compared with "
                             "(default build/pythonfmu/system.ssp; skipped where it is missing)")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, n = 6 and 12 only")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    ensure_built(args.ssp)
    python_ssp = args.pythonfmu_ssp if Path(args.pythonfmu_ssp).exists() else None
    result = run_all(args.ssp, quick=args.quick, python_ssp=python_ssp)
    print(format_report(result))
    print(f"\nJSON: {write_json(result, args.json)}")
