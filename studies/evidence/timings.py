"""The timings tier: what the benchmark measures (``studies.bench``: warm-up, repeats, fresh
interpreters, routes interleaved so that a slow spell of the shared machine hits all alike), and
``make run`` / ``make test`` on a fresh clone. A ratio "A is k x B" is measured with A and B in
the same run.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from .catalogue import CATALOGUE, MASTER, MODEL, STUDIES, SUITE, Column, Probe, Spec, Table
from .store import ROOT

ROUTES = {"native_c_loop": "project master, native pair (its C stepping loop)",
          "native_python_loop": "project master, native pair, its Python stepping loop",
          "pythonfmu": "project master, pythonfmu pair",
          "fmpy_simulate": "`fmpy simulate build/system.ssp`, start-up subtracted",
          "c_host": "C host (cosim/c_host/fmi_host.c), stepping",
          "limit": "both kernels in one C program (cosim/c_host/limit.c)",
          "numpy_in_process": "in-process numpy model and controller, no FMUs"}


def _us(stat: dict, factor: float = 1.0) -> dict:
    return {"value": factor * stat["median"], "median": factor * stat["median"], "min": factor * stat["min"],
            "max": factor * stat["max"], "n": stat["n"]}


def routes(ctx) -> dict:
    """µs a step of the paper's closed loop (20 s, 0.01 s, n = 6) by every route, the master's
    routes interleaved in fresh processes (studies.bench.routes.native_routes), and the ratios
    measured in that run."""
    from ssp import wiring
    from studies.bench.common import in_subprocess, stats
    from studies.bench.routes import in_process_baseline, native_routes
    nat = native_routes(ctx.ssp, ctx.pythonfmu_ssp, rounds=3, repeats=3, quick=True)
    m = nat["master"]
    out = {"route.native_c_loop": _us(m["native pair"]["per_step_us"]["total"]),
           "route.native_python_loop": _us(m["native pair, Python loop"]["per_step_us"]["total"]),
           "route.pythonfmu": _us(m["pythonfmu pair"]["per_step_us"]["total"])}
    steps = wiring.STOP_TIME / wiring.STEP_SIZE
    base = [w for _ in range(2) for w in in_subprocess(in_process_baseline, repeats=3)["walls"]]
    out["route.numpy_in_process"] = _us(stats([1e6 * w / steps for w in base]))
    rtf = nat["fmpy_simulate"]["rtf_without_startup"]
    out["route.fmpy_simulate"] = 1e6 * wiring.STEP_SIZE / rtf if rtf else float("nan")
    out["route.c_host"] = _us(nat["c_host"]["per_step_us"]) if nat["c_host"] else float("nan")
    out["route.limit"] = _us(nat["limit"]["per_step_us"]) if nat["limit"] else float("nan")
    out["ratio.native_over_pythonfmu"] = out["route.pythonfmu"]["value"] / out["route.native_c_loop"]["value"]
    out["ratio.master_over_limit"] = out["route.native_c_loop"]["value"] / out["route.limit"]["value"] \
        if nat["limit"] else float("nan")
    for name, rate in nat["sweep"].items():
        out[{"pythonfmu pair, CSV": "sweep.pythonfmu_csv", "native pair, CSV": "sweep.native_csv",
             "native pair, npz": "sweep.native_npz"}[name]] = rate
    return out


def batch(ctx) -> dict:
    """The batch runner and a 500-variant sweep against the stepping around them
    (studies.bench.batch.batch_rows)."""
    from studies.bench.batch import batch_rows
    r = batch_rows(ctx.ssp, rounds=2, turns=6)
    return {"batch.stepping_ms": r["stepping_ms"], "batch.batch_over_stepping": r["batch_ratio"],
            "batch.sweep_over_stepping": r["sweep_ratio"], "batch.sweep_per_minute": r["sweep_per_minute"]}


def fit_time(ctx) -> dict:
    """Wall seconds of the fit of c_t, c_n, m (studies.bench.fit), one core and two workers."""
    from studies.bench.fit import fit_times
    r = fit_times(ctx.ssp, repeats=3)
    return {"fit.one_core_s": _us(r["one_core_s"]), "fit.two_workers_s": _us(r["two_workers_s"])}


def contact_loop(ctx) -> dict:
    """The contact-aware gait among pegs (obstacle_aided, 60 s) through the master."""
    from studies.bench.obstacles import contact_loop as measure
    r = measure(ctx.obstacle_ssp, rounds=2, repeats=1)
    return {"contact_loop.us_per_step": _us(r["per_step_us"]["total"]), "contact_loop.rtf": r["rtf"]["median"],
            "contact_loop.wall_s": _us(r["wall_s"])}


def contact_search(ctx) -> dict:
    """The compiled plant's RK4 step at states of the obstacle_aided run: with the grid search,
    a scan of every peg, the search alone, no pegs (studies.bench.obstacles.contact_search_cost)."""
    from studies.bench.obstacles import contact_search_cost
    r = contact_search_cost(ctx.obstacle_ssp)
    if r is None:
        return {}
    us = r["rk4_step_us"]
    return {"contact_search.pegs": r["pegs"], "contact_search.grid_us": _us(us["grid"]),
            "contact_search.scan_us": _us(us["scan"]), "contact_search.search_only_us": _us(us["search only"]),
            "contact_search.no_pegs_us": _us(us["no pegs"]), "contact_search.search_share": 100 * r["search_share"],
            "contact_search.contact_share": 100 * r["contact_share"],
            "contact_search.scan_over_grid": r["scan_over_grid"]}


def viewer(ctx) -> dict:
    """The viewer's page of a 20 s and a 600 s closed-loop run at h = 0.01 s: sizes, and in
    headless Chromium its first frame and playback (studies.bench.viewer)."""
    from studies.bench.viewer import viewer_figures
    r = viewer_figures(ctx.ssp)
    out = {"viewer.csv_mb": r["csv_mb"], "viewer.page_mb": r["page_mb"], "viewer.long_page_mb": r["long_page_mb"]}
    if r["first_frame_ms"] is not None:
        out |= {"viewer.first_frame_ms": _us(r["first_frame_ms"]), "viewer.fps": _us(r["fps"]),
                "viewer.plots": r["plots"], "viewer.long_first_frame_ms": _us(r["long_first_frame_ms"])}
    return out


def _clone(name: str) -> Path:
    """A fresh clone of this repository's HEAD (the committed tree: a dirty work tree is
    recorded as such, not measured), beside the repository, as CI's clone is: what the set-up
    finds next to the project (the OMSimulator archive) it finds there too. Removed by
    :func:`_removed`."""
    folder = Path(tempfile.mkdtemp(prefix=f".evidence-{name}-", dir=ROOT.parent))
    subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", str(ROOT), str(folder)], check=True)
    return folder


def _removed(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


def _timed_make(target: str, folder: Path, env: dict) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(["make", target], cwd=folder, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"make {target} on a fresh clone failed ({proc.returncode}): {proc.stderr[-500:]}")
    return wall, proc.stdout


def _clean_env(folder: Path) -> dict:
    """The environment of a new user: a compile cache of its own (nothing compiled before)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTEST", "CI"))}
    return {**env, "SNAKE_COSIM_CACHE": str(folder / ".compile-cache")}


def make_on_a_fresh_clone(target: str) -> tuple[float, str]:
    """(wall seconds, stdout) of ``make TARGET`` on a fresh clone beside the repository, with
    an empty compile cache (pip's cache as the machine has it); the clone removed after."""
    folder = _clone(target)
    try:
        return _timed_make(target, folder, _clean_env(folder))
    finally:
        _removed(folder)


def fresh_clone_run(ctx) -> dict:
    """``make run`` on a fresh clone."""
    return {"fresh_clone.make_run_s": make_on_a_fresh_clone("run")[0]}


def fresh_clone_test(ctx) -> dict:
    """``make test`` (what CI runs) on a fresh clone: its wall time and its counts."""
    import re
    wall, stdout = make_on_a_fresh_clone("test")
    counts = {k: 0 for k in ("passed", "skipped", "xfailed")}
    summary = next((ln for ln in reversed(stdout.splitlines()) if " passed" in ln), "")
    for number, word in re.findall(r"(\d+) (passed|skipped|xfailed)", summary):
        counts[word] = int(number)
    pytest_s = re.search(r" in ([\d.]+)s", summary)
    return {"fresh_clone.make_test_s": wall, "fresh_clone.pytest_s": float(pytest_s[1]) if pytest_s else None,
            "fresh_clone.tests_passed": counts["passed"], "fresh_clone.tests_skipped": counts["skipped"],
            "fresh_clone.tests_xfailed": counts["xfailed"]}


def _register_viewer(run: tuple) -> None:
    CATALOGUE.add(Probe("viewer", "timings", {
        "viewer.csv_mb": Spec("MB", "the CSV of a 20 s closed-loop run at h = 0.01 s (2,001 rows)", ".2f"),
        "viewer.page_mb": Spec("MB", "its viewer page (every column as float64)", ".2f"),
        "viewer.long_page_mb": Spec("MB", "the page of a 600 s run at h = 0.01 s (60,001 rows)", ".0f"),
        "viewer.first_frame_ms": Spec("ms", "the 20 s page opened in headless Chromium: navigation to first frame",
                                      ".0f"),
        "viewer.fps": Spec("frames/s", "its playback at 1x", ".0f"),
        "viewer.plots": Spec("", "the plots shown during that playback", ".0f"),
        "viewer.long_first_frame_ms": Spec("ms", "the 600 s page: navigation to first frame", ".0f")},
        run + ("snake_system/viewer.*", "snake_system/scene.py", "studies/view.py"), viewer,
        "the viewer's pages of a 20 s and a 600 s run, opened in headless Chromium"))


def _register() -> None:
    run = MODEL + MASTER + ("studies/bench/*.py",)
    specs = {f"route.{k}": Spec("µs", text, ".2f") for k, text in ROUTES.items()}
    specs.update({
        "ratio.native_over_pythonfmu": Spec("×", "pythonfmu pair / native pair, µs a step (same run)", ".1f"),
        "ratio.master_over_limit": Spec("×", "project master (native, C loop) / the limit, µs a step", ".2f"),
        "sweep.pythonfmu_csv": Spec("variants/min", "a sweep of 4 variants, one worker, pythonfmu pair, CSV, the "
                                                    "pool's start-up included", ".0f"),
        "sweep.native_csv": Spec("variants/min", "a sweep of 4 variants, one worker, native pair, CSV, the pool's "
                                                 "start-up included", ".0f"),
        "sweep.native_npz": Spec("variants/min", "a sweep of 4 variants, one worker, native pair, npz, the pool's "
                                                 "start-up included", ".0f")})
    CATALOGUE.add(Probe("routes", "timings", specs, run, routes,
                        "the closed loop by every route; sweeps of one worker"))
    CATALOGUE.add(Probe("batch", "timings", {
        "batch.stepping_ms": Spec("ms", "stepping of one 20 s closed-loop variant", ".2f"),
        "batch.batch_over_stepping": Spec("×", "batch API per variant / stepping", ".2f"),
        "batch.sweep_over_stepping": Spec("×", "sweep of 500 variants, --workers 1 --format npz, per variant / "
                                               "stepping", ".2f"),
        "batch.sweep_per_minute": Spec("variants/min", "that sweep's variants a minute", ".0f")},
        run + ("studies/sweep/*.py",), batch, "the batch runner and a 500-variant sweep"))
    CATALOGUE.add(Probe("fit_time", "timings", {
        "fit.one_core_s": Spec("s", "fit of c_t, c_n, m, one core", ".2f"),
        "fit.two_workers_s": Spec("s", "the same fit, two workers", ".2f")},
        run + ("studies/fit.py",), fit_time, "the fit of c_t, c_n, m from a 20 s record"))
    CATALOGUE.add(Probe("contact_loop", "timings", {
        "contact_loop.us_per_step": Spec("µs", "obstacle_aided (60 s among pegs), a master step", ".0f"),
        "contact_loop.rtf": Spec("", "its real-time factor", ".1f"),
        "contact_loop.wall_s": Spec("s", "its wall time", ".1f")}, run, contact_loop,
        "the contact-aware gait among pegs, 60 s"))
    CATALOGUE.add(Probe("contact_search", "timings", {
        "contact_search.pegs": Spec("", "pegs of the obstacle_aided field", ".0f"),
        "contact_search.grid_us": Spec("µs", "the plant's RK4 step among them, the grid search", ".2f"),
        "contact_search.scan_us": Spec("µs", "the same step, a scan of every peg", ".2f"),
        "contact_search.search_only_us": Spec("µs", "the same step, the search alone (every reach 0)", ".2f"),
        "contact_search.no_pegs_us": Spec("µs", "the same step without pegs", ".2f"),
        "contact_search.search_share": Spec("%", "the search's share of the grid's step", ".0f"),
        "contact_search.contact_share": Spec("%", "the contact's share (search and law) of that step", ".0f"),
        "contact_search.scan_over_grid": Spec("×", "the scan's step / the grid's", ".1f")}, run,
        contact_search, "the plant's step among the pegs at states of the obstacle_aided run, by contact search"))
    _register_viewer(run)
    everything = MODEL + MASTER + STUDIES + SUITE + ("snake_cli/*.py", ".ci/run")
    CATALOGUE.add(Probe("fresh_clone_run", "timings", {
        "fresh_clone.make_run_s": Spec("s", "make run on a fresh clone", ".0f")}, everything, fresh_clone_run,
        "make run on a fresh clone"))
    CATALOGUE.add(Probe("fresh_clone_test", "timings", {
        "fresh_clone.make_test_s": Spec("s", "make test on a fresh clone", ".0f"),
        "fresh_clone.pytest_s": Spec("s", "its pytest run (the rest: the set-up and ruff)", ".0f"),
        "fresh_clone.tests_passed": Spec("", "tests passed", ".0f"),
        "fresh_clone.tests_skipped": Spec("", "tests skipped (each declared)", ".0f"),
        "fresh_clone.tests_xfailed": Spec("", "strict expected failures", ".0f")}, everything, fresh_clone_test,
        "make test on a fresh clone"))
    CATALOGUE.tables["routes"] = Table(
        "routes", "route (closed loop, 20 s, n = 6)", (Column("µs a step, median (min–max)", "", spread=True),),
        tuple((text, f"route.{k}") for k, text in ROUTES.items()), "timings")
    CATALOGUE.tables["first_run"] = Table(
        "first_run", "command, fresh clone", (Column("wall time [s]", ""),),
        (("`make run`", "fresh_clone.make_run_s"), ("`make test`", "fresh_clone.make_test_s"),
         ("of which pytest", "fresh_clone.pytest_s")), "timings")


_register()
