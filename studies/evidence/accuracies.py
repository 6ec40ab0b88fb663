"""The accuracies tier: how far the project's results are from their references.

* the paper's runs against ``tests/data`` (the regression anchor), numpy and compiled builds;
* the two flavours against each other;
* the closed loop's figures (speed against v*, heading against xi*, peak torque);
* every foreign tool against the project master (the cross-tool table);
* a fit's estimates against the truth of a synthetic record;
* the path-following loops' cross-track errors.
"""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from .catalogue import CATALOGUE, MASTER, MODEL, Column, Probe, Spec, Table, grouped_specs

PAPER_SETS = ("straight_gait", "turning_gait", "closed_loop")
DATA = Path(__file__).resolve().parents[2] / "tests" / "data"


def _columns(text: str) -> dict[str, np.ndarray]:
    lines = text.splitlines()
    header = lines[0].split(",")
    cells = np.array([line.split(",") for line in lines[1:]], dtype=float)
    return {name: cells[:, j] for j, name in enumerate(header)}


def worst_relative(actual: dict, expected: dict) -> float:
    """Largest |a - b| / max |b| over the reference's columns."""
    worst = 0.0
    for name, b in expected.items():
        scale = max(float(np.abs(b).max()), 1e-300)
        worst = max(worst, float(np.abs(actual[name] - b).max()) / scale)
    return worst


def _paper_run(ssp, parameter_set, folder: Path) -> dict:
    from cosim.master import simulate
    out = folder / f"{parameter_set}.csv"
    simulate(ssp, parameter_set, output=out)
    return _columns(out.read_text())


def regression(ctx) -> dict:
    """The paper's three runs, numpy build and compiled build, against tests/data."""
    out = {}
    for build, ssp in (("numpy", ctx.numpy_ssp), ("kernel", ctx.ssp)):
        worst = 0.0
        for pset in PAPER_SETS:
            expected = _columns(gzip.decompress((DATA / f"{pset}.csv.gz").read_bytes()).decode())
            worst = max(worst, worst_relative(_paper_run(ssp, pset, ctx.tmp), expected))
        out[f"regression.{build}_worst"] = worst
    return out


def flavours(ctx) -> dict:
    """The closed loop of the native FMUs against the pythonfmu flavour's (the same kernels)."""
    from cosim.master import simulate
    a, b = simulate(ctx.ssp, "closed_loop"), simulate(ctx.pythonfmu_ssp, "closed_loop")
    names = [n for n in b.dtype.names if n in a.dtype.names]
    return {"flavours.closed_loop_worst": worst_relative({n: a[n] for n in names}, {n: b[n] for n in names})}


def closed_loop(ctx) -> dict:
    """The paper's closed loop (20 s): phase-averaged speed against v*, heading against xi*."""
    from cosim.master import simulate
    from cosim.system import as_system
    from snake_system.body import snake_parameters
    from studies.report import closed_loop_metrics
    system = as_system(ctx.ssp)
    mass = float(snake_parameters(system, "closed_loop").m.sum())
    m = closed_loop_metrics(simulate(ctx.ssp, "closed_loop"), system.value_of("closed_loop", {}, "controller.v_ref"),
                            system.value_of("closed_loop", {}, "controller.xi_ref"), mass)
    return {"closed_loop.speed_above_ref": m["v_error"], "closed_loop.heading_error": abs(m["xi_error"]),
            "closed_loop.peak_torque": m["u_max"], "closed_loop.tracking_rms": m["tracking_rms"]}


CROSS_SETS = ("closed_loop", "straight_gait")
#: the records of each tool on each set: unit, what, format
TOOL_FIELDS = {"w_x": ("m", "final w_x", ".4f"), "w_y": ("m", "final w_y", ".4f"),
               "mean_v": ("m/s", "mean v over the last 5 s", ".4f"),
               "d_pos": ("%", "final position against the master", ".2f"),
               "d_v": ("%", "mean speed against the master", ".3f")}


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label.lower()).strip("_")


def _tools() -> list[str]:
    from snake_system.runners import RUNNERS
    return [r.label for r in RUNNERS.values()]


def cross_tool(ctx) -> dict:
    """Every registered runner on the closed loop and the straight gait: final centre of mass,
    mean speed over the last 5 s, their differences to the project master."""
    from studies.cross_tool import compare
    out: dict = {}
    for row in compare(ctx.ssp, CROSS_SETS):
        key = f"cross_tool.{row['set']}.{_slug(row['tool'])}"
        if "error" in row:
            raise RuntimeError(f"{row['tool']} could not run {row['set']}: {row['error']}")
        out.update({f"{key}.w_x": row["w_x"], f"{key}.w_y": row["w_y"], f"{key}.mean_v": row["mean_v"],
                    f"{key}.d_pos": 100 * row["d_pos"], f"{key}.d_v": 100 * row["d_v"]})
    return out


FIT_TRUTH = {"plant.c_t": 0.13, "plant.c_n": 7.0, "plant.m": 1.2}


def fit_errors(ctx) -> dict:
    """A fit of c_t, c_n and m from a noiseless 20 s closed-loop record, started 30 % off."""
    from studies.bench.fit import COLUMNS, SPECS
    from studies.fit import fit, record_run
    path = record_run(ctx.ssp, "closed_loop", FIT_TRUTH, COLUMNS, ctx.tmp / "record.csv")
    result = fit(ctx.ssp, path, SPECS, "closed_loop")
    errors = np.abs(result.estimates / np.array([FIT_TRUTH[n] for n in result.names]) - 1)
    return {"fit.largest_relative_error": float(errors.max()), "fit.model_runs": float(result.evaluations)}


#: the path-following sets and the figures of merit each is judged by (studies.path_following)
PATH_FIGURES = {"line": ("first", "stays", "rms", "offset"), "line_los": ("first", "stays", "rms", "offset"),
                "circle": ("stays", "rms", "offset"), "circle_los": ("stays", "rms", "offset"),
                "line_slope": ("first", "stays", "rms", "offset"),
                "line_slope_los": ("first", "stays", "rms", "offset"),
                "zigzag": ("corner_max",), "zigzag_los": ("corner_max",)}
PATH_LABELS = {"line": "line, integral LOS + ff", "line_los": "line, plain LOS",
               "circle": "circle, integral LOS + ff", "circle_los": "circle, plain LOS",
               "line_slope": "line across 5°, integral LOS + ff", "line_slope_los": "line across 5°, plain LOS",
               "zigzag": "zig-zag, integral LOS + ff, 10 m fillets", "zigzag_los": "zig-zag, plain LOS, sharp corners"}
PATH_SPECS = {"first": ("s", "first within 0.2 m", ".1f"), "stays": ("s", "within 0.2 m for good from", ".2f"),
              "rms": ("m", "steady cross-track RMS", ".3f"), "offset": ("m", "gait-averaged steady offset", ".3f"),
              "corner_max": ("m", "largest error near a corner", ".2f")}


def path_following(ctx) -> dict:
    """The guidance loops of path_following.ssp, best law and plain LOS on every path: when the
    snake is first and for good within 0.2 m of the path, the steady RMS and offset, the
    largest error near a corner. A time never reached is recorded as such."""
    from studies.path_following import measure_sets, run_sets
    measured = measure_sets(run_sets(ctx.path_ssp, sets=tuple(PATH_FIGURES)))
    out: dict = {}
    for name, keys in PATH_FIGURES.items():
        for key in keys:
            value = measured[name][key]
            out[f"path.{name}.{key}"] = {"value": None, "shown": "never"} if value is None else value
    return out


ME_STEPS = {"10ms": 0.01, "5ms": 0.005, "1ms": 0.001}


def model_exchange(ctx) -> dict:
    """The closed loop through Model Exchange as one ODE (cosim.continuous, the paper's
    continuous-time model) against the co-simulation at h = 10, 5, 1 ms: the largest distance
    between the centres of mass, relative to the distance travelled (first order in h)."""
    from cosim.continuous import continuous_run
    from cosim.master import simulate
    from studies.continuous import deviation, path_length
    continuous = continuous_run(ctx.ssp, "closed_loop")
    distance = path_length(continuous)
    return {f"me_vs_cs.closed_loop.{key}": float(deviation(simulate(ctx.ssp, "closed_loop", step_size=h),
                                                              continuous, h).max()) / distance
            for key, h in ME_STEPS.items()}


def fit_coverage(ctx) -> dict:
    """The coverage case of docs/fitting.md, 30 noise draws, with the fit's re-weighting and
    without it (studies.fit_study.coverage)."""
    from studies.fit_study import coverage
    out = {}
    for key, reweight in (("weighted", True), ("unweighted", False)):
        for name, c in coverage(ctx.ssp, reweight=reweight).items():
            out[f"fit_coverage.{key}.{name}.coverage"] = 100.0 * c["coverage"]
            out[f"fit_coverage.{key}.{name}.scatter"] = c["scatter"]
    return out


def _register() -> None:
    run = MODEL + MASTER
    CATALOGUE.add(Probe("regression", "accuracies", {
        "regression.numpy_worst": Spec("", "numpy build against tests/data, largest difference / column scale", ".1e"),
        "regression.kernel_worst": Spec("", "compiled build against tests/data, largest difference / column scale",
                                        ".1e")}, run + ("tests/data/*.csv.gz",), regression,
        "the paper's three runs, numpy and compiled builds, against tests/data"))
    CATALOGUE.add(Probe("flavours", "accuracies", {
        "flavours.closed_loop_worst": Spec("", "native against pythonfmu flavour, largest difference / scale",
                                           ".1e")}, run, flavours, "the closed loop in both flavours"))
    CATALOGUE.add(Probe("closed_loop", "accuracies", {
        "closed_loop.speed_above_ref": Spec("%", "phase-averaged final speed above v*", ".1f"),
        "closed_loop.heading_error": Spec("rad", "final heading error |xi - xi*|", ".2g"),
        "closed_loop.peak_torque": Spec("N·m", "largest joint torque", ".0f"),
        "closed_loop.tracking_rms": Spec("rad", "joint tracking RMS over the last 5 s", ".3f")},
        run + ("studies/report.py",), closed_loop, "the paper's closed loop, 20 s"))
    CATALOGUE.add(Probe("model_exchange", "accuracies", {
        f"me_vs_cs.closed_loop.{key}": Spec("", f"co-simulation at h = {h * 1e3:g} ms against Model Exchange "
                                                "(one ODE): largest distance of the centres of mass / distance "
                                                "travelled", ".1e")
        for key, h in ME_STEPS.items()}, run + ("studies/continuous.py",), model_exchange,
        "the closed loop as one ODE through Model Exchange against the co-simulation"))
    tool_specs = {}
    for pset in CROSS_SETS:
        for label in _tools():
            tool_specs.update(grouped_specs(f"cross_tool.{pset}.{_slug(label)}", label, TOOL_FIELDS))
    CATALOGUE.add(Probe("cross_tool", "accuracies", tool_specs, run + ("studies/cross_tool.py",), cross_tool,
                        "make cross-tool: every runner on the closed loop and the straight gait"))
    coverage_specs = {}
    for key, label in (("weighted", "the fit (noise-weighted)"),
                       ("unweighted", "the fit without its re-weighting (weighted by the signals' spread)")):
        for name in ("c_t", "c_n"):
            coverage_specs.update(grouped_specs(f"fit_coverage.{key}.{name}", f"{label}, {name}", {
                "coverage": ("%", "95 % intervals that hold the truth, of 30 noise draws", ".0f"),
                "scatter": ("", "the estimates' standard deviation / the mean standard error", ".2f")}))
    CATALOGUE.add(Probe("fit_coverage", "accuracies", coverage_specs,
                        run + ("studies/fit.py", "studies/fit_study.py"), fit_coverage,
                        "repeated-sampling coverage of the fit's intervals, 30 noise draws, with and without "
                        "its re-weighting"))
    CATALOGUE.add(Probe("fit", "accuracies", {
        "fit.largest_relative_error": Spec("", "largest relative error of c_t, c_n, m", ".1e"),
        "fit.model_runs": Spec("", "model runs of the fit", ".0f")}, run + ("studies/fit.py", "studies/bench/fit.py"),
        fit_errors, "a fit of c_t, c_n, m from a 20 s closed-loop record, 30 % off"))
    path_specs = {f"path.{name}.{key}": Spec(PATH_SPECS[key][0], f"{PATH_LABELS[name]}: {PATH_SPECS[key][1]}",
                                             PATH_SPECS[key][2]) for name, keys in PATH_FIGURES.items() for key in keys}
    CATALOGUE.add(Probe("path_following", "accuracies", path_specs, run + ("studies/path_following.py",),
                        path_following, "path_following.ssp: every path, best law and plain LOS, 80 s"))
    CATALOGUE.tables["path_following"] = Table(
        "path_following", "path, law", tuple(Column(f"{PATH_SPECS[k][1]} [{PATH_SPECS[k][0]}]", f".{k}")
                                             for k in PATH_SPECS),
        tuple((PATH_LABELS[name], f"path.{name}") for name in PATH_FIGURES), "accuracies")
    rows = tuple((f"{pset} / {label}", f"cross_tool.{pset}.{_slug(label)}") for pset in CROSS_SETS
                 for label in _tools())
    CATALOGUE.tables["cross_tool"] = Table(
        "cross_tool", "set / tool", (Column("w_x [m]", ".w_x"), Column("w_y [m]", ".w_y"),
                                     Column("mean v [m/s]", ".mean_v"), Column("Δ position [%]", ".d_pos"),
                                     Column("Δ mean v [%]", ".d_v")), rows, "accuracies")


_register()
