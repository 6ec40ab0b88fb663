"""The same system.ssp in the project master, the container (``fmpy simulate``), libcosim and
ecos (in-process and CLI), and fmpy's minimal SSP runner.

Two step orders are in use. Gauss-Seidel (project master default, fmpy's container): plant
outputs reach the controller before u is read, so u_k = C(y_k). Jacobi (libcosim, ecos, fmpy's
minimal runner, and the project master with algorithm="jacobi"): every FMU steps, then values
are exchanged, so the controller acts on the plant one communication step late.

* Masters with the same step order must agree to the precision of the CSV they write
  (libcosim and ecos round to 6 significant digits): far inside the 0.5 % bound.
* Mean speed over the last 5 s agrees within 0.5 % across all tools.
* The final centre of mass differs across step orders: a one-step (10 ms) delay in the inner
  joint loop, whose fast mode is at B Kd ~ 95 1/s (omega h ~ 1), changes the closed loop's path
  by ~2 % at h = 10 ms (0.4 % for the open-loop straight gait). This is the masters'
  discretisation, not the FMUs: the Jacobi result moves toward the converged Gauss-Seidel one
  as h shrinks (checked below), and with the same order the tools agree exactly.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from cosim.master import simulate
from experiments.obstacles import OBSTACLE_SETS
from experiments.paths import PATH_SETS
from experiments.sets import PARAMETER_SETS
from snake_system import runners

pytestmark = pytest.mark.cross_tool

SETS = ["closed_loop", "straight_gait"]
CROSS_ORDER_BOUND = {"closed_loop": 0.03, "straight_gait": 0.005}


def final_position(r):
    return np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])


def mean_speed(r):
    t = r["time"]
    return r["plant.v"][t >= t[-1] - 5.0 - 1e-9].mean()


def master(ssp, pset, **kw):
    r = simulate(ssp, pset, **kw)
    return {k: r[k] for k in r.dtype.names}


def tool_or_skip(fn):
    """fn()'s result; skipped where the tool is absent. A tool process killed by a signal is
    run once more, with a warning: the ecos CLI aborted once in a CI run ("corrupted
    double-linked list", SIGABRT) and in none of 2096 runs repeated here, so one crash is
    taken as the tool's rare defect (docs/tools.md); two in a row fail."""
    try:
        try:
            return fn()
        except runners.ToolCrashed as exc:
            warnings.warn(f"retried once: {exc}", stacklevel=2)
            return fn()
    except runners.ToolUnavailable as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def runs(ssp_path):
    out = {}
    for pset in SETS:
        out[pset] = {
            "master": master(ssp_path, pset),
            "master-jacobi": master(ssp_path, pset, algorithm="jacobi"),
            "container": runners.RUNNERS["fmpy-container"].run(ssp_path, pset),
        }
    return out


@pytest.mark.parametrize("pset", SETS)
def test_container_equals_project_master(runs, pset):
    r, c = runs[pset]["master"], runs[pset]["container"]
    np.testing.assert_allclose(c["time"], r["time"], atol=1e-9)
    np.testing.assert_allclose(final_position(c), final_position(r), rtol=1e-9)
    assert mean_speed(c) == pytest.approx(mean_speed(r), rel=1e-9)


@pytest.mark.parametrize("pset", SETS)
@pytest.mark.parametrize("tool", ["libcosim", "ecos", "ecos-cli", "fmpy-ssp"])
def test_foreign_masters_agree(ssp_path, runs, pset, tool):
    r = tool_or_skip(lambda: runners.RUNNERS[tool].run(ssp_path, pset))
    assert r["time"][-1] == pytest.approx(20.0, abs=1e-9)
    jacobi, gs = runs[pset]["master-jacobi"], runs[pset]["master"]
    pos = final_position(r)
    # same step order: equal up to the tool's CSV rounding (6 digits) - fmpy's minimal runner
    # has its own variant of Jacobi (set, step, get per component), still within 0.5 %
    same = 1e-5 if tool != "fmpy-ssp" else 0.005
    assert np.linalg.norm(pos - final_position(jacobi)) < same * np.linalg.norm(pos)
    assert mean_speed(r) == pytest.approx(mean_speed(jacobi), rel=same)
    # across step orders
    assert mean_speed(r) == pytest.approx(mean_speed(gs), rel=0.005)
    assert np.linalg.norm(pos - final_position(gs)) < CROSS_ORDER_BOUND[pset] * np.linalg.norm(pos)


MATRIX_STOP = 2.0       # s: every set of both archives in every tool, kept short for the suite
MATRIX_TOOLS = sorted(set(runners.RUNNERS) - {"master", "master-jacobi", "omsimulator-cli"})
SYSTEM_SETS = list(PARAMETER_SETS)
PATH_SETS = list(PATH_SETS)
OBSTACLE_SETS = list(OBSTACLE_SETS)
#: the sets among pegs
PEG_SETS = ["peg_field", *OBSTACLE_SETS]


def same_order_tolerance(tool, pset):
    """Relative bound on the final CoM against the project master of the tool's own order:
    Gauss-Seidel tools (container, OMSimulator) exactly but for their CSV digits (the C host's
    17 digits: to round-off); libcosim and
    ecos to their CSV's 6 digits; fmpy's runner, whose own order (set, step, get per component
    in turn) differs from both, 2 % (measured up to 1.4 % in these 2 s runs, where the start-up
    dominates; 0.5 % over the paper's 20 s, test above); 50 % where the gaits push off pegs
    (measured 34 %: a step's lag changes which peg is hit first), 25 % of the path among pegs, and with
    the guidance in the loop, whose set-point it does not pass on before the first step (the
    controller starts on its inputs' start values: 0.2-0.3 m after 2 s, 1.1 % after 20 s)."""
    if tool == "fmpy-ssp":
        return 0.5 if pset in OBSTACLE_SETS else 0.25 if pset in PEG_SETS or pset in PATH_SETS else 0.02
    if pset in OBSTACLE_SETS:
        # among the pegs that the gaits push on, round-off grows: the C host steps by h, the
        # master by t_{k+1} - t_k (an ulp apart; the plant's adaptive steps follow), 3e-12 after
        # 2 s; ecos and libcosim's 6 CSV digits: 1.1e-5
        return {"fmpy-container": 1e-9, "omsimulator": 1e-9, "c-host": 1e-9}.get(tool, 1e-4)
    # adaptive sets too: every set names its integrator (ssp/wiring.py), so a tool that applies
    # a set over the default set's values (fmpy's container) runs the set's integrator; before
    # that, the container ran the adaptive sets with the default set's RK4, 1e-7..3e-4 away
    return {"fmpy-container": 1e-9, "omsimulator": 1e-9, "c-host": 1e-12}.get(tool, 1e-5)


@pytest.fixture(scope="module")
def masters(ssp_path, path_ssp, obstacle_ssp):
    return {(pset, order): master(package, pset, stop_time=MATRIX_STOP, algorithm=order)
            for package, sets in ((ssp_path, SYSTEM_SETS), (path_ssp, PATH_SETS), (obstacle_ssp, OBSTACLE_SETS))
            for pset in sets for order in ("gauss-seidel", "jacobi")}


def set_variables(pset: str) -> set[str]:
    """The variables a set gives a value, without their index (``plant.c_n[2]`` -> ``plant.c_n``)."""
    from experiments.obstacles import OBSTACLE_SETS as obstacle
    from experiments.paths import PATH_SETS as path
    return {name.split("[")[0] for name in {**PARAMETER_SETS, **path, **obstacle}[pset]}


def covering_design(sets: list[str], tools: list[str]) -> list[tuple[str, str]]:
    """(tool, set) cases such that every tool applies every variable any set gives a value
    (its own way of choosing a set, for every variable), and every set runs in a tool of each
    step order: per tool a greedy cover of the sets' variables (the set adding most of what is
    left first, ties to the tool's own rotation of the sets so that the tools spread over
    them), then a set still missing a step order goes to the least loaded tool of that order."""
    universe = set().union(*(set_variables(s) for s in sets))
    chosen: dict[str, list[str]] = {t: [] for t in tools}
    for k, tool in enumerate(tools):
        left, turn = set(universe), sets[k % len(sets):] + sets[:k % len(sets)]
        while left:
            best = max(turn, key=lambda s: len(set_variables(s) & left))
            chosen[tool].append(best)
            left -= set_variables(best)
    for pset in sets:
        for order in ("gauss-seidel", "jacobi"):
            of_order = [t for t in tools if runners.RUNNERS[t].step_order == order]
            if not any(pset in chosen[t] for t in of_order):
                chosen[min(of_order, key=lambda t: len(chosen[t]))].append(pset)
    return [(tool, pset) for tool in tools for pset in sets if pset in chosen[tool]]


MATRIX = covering_design(SYSTEM_SETS + PATH_SETS + OBSTACLE_SETS, MATRIX_TOOLS)


def test_the_matrix_covers_every_variable_in_every_tool_and_every_set_in_both_step_orders():
    """The design above, checked against its promise (and a full matrix would be 7 x 21)."""
    sets = SYSTEM_SETS + PATH_SETS + OBSTACLE_SETS
    universe = set().union(*(set_variables(s) for s in sets))
    for tool in MATRIX_TOOLS:
        assert set().union(*(set_variables(s) for t, s in MATRIX if t == tool)) == universe, tool
    for pset in sets:
        assert {runners.RUNNERS[t].step_order for t, s in MATRIX if s == pset} == {"gauss-seidel", "jacobi"}, pset
    assert len(MATRIX) < 0.6 * len(MATRIX_TOOLS) * len(sets)


@pytest.mark.parametrize("tool,pset", MATRIX)
def test_every_tool_runs_the_sets_of_the_covering_design(ssp_path, path_ssp, obstacle_ssp, masters, pset, tool):
    """The parameter sets of system.ssp, path_following.ssp and obstacle_aided.ssp in the tools
    of the covering design (every tool applies every variable a set gives, each set runs in
    both step orders), each tool choosing the set its own way (docs/running.md, the table),
    against the project master of the tool's step order."""
    package = path_ssp if pset in PATH_SETS else obstacle_ssp if pset in OBSTACLE_SETS else ssp_path
    runner = runners.RUNNERS[tool]
    r = tool_or_skip(lambda: runner.run(package, pset, stop_time=MATRIX_STOP))
    assert r["time"][-1] == pytest.approx(MATRIX_STOP, abs=1e-9)
    ours = masters[pset, runner.step_order]
    scale = max(np.linalg.norm(final_position(ours)), 1.0)
    assert np.linalg.norm(final_position(r) - final_position(ours)) < same_order_tolerance(tool, pset) * scale


@pytest.mark.parametrize("pset", ["closed_loop", "peg_field"])
def test_the_omsimulator_cli_runs_the_package(ssp_path, masters, pset):
    """With OMSimulator's own annotation in the SSD (a vendor annotation the others ignore) its
    C++ CLI imports the package; it equals the Gauss-Seidel master to its CSV digits."""
    r = tool_or_skip(lambda: runners.RUNNERS["omsimulator-cli"].run(ssp_path, pset, stop_time=MATRIX_STOP))
    ours = masters[pset, "gauss-seidel"]
    scale = max(np.linalg.norm(final_position(ours)), 1.0)
    assert np.linalg.norm(final_position(r) - final_position(ours)) < 1e-9 * scale


PATH_STOP = 20.0


@pytest.mark.parametrize("tool", MATRIX_TOOLS)
def test_every_tool_runs_the_three_component_path_following(path_ssp, tool):
    """path_following.ssp (plant, guidance, controller; the circle) in every tool, against the
    project master of the tool's step order, with the tolerances above; fmpy's runner, whose
    own order (set, step, get per component in turn) delays the guidance's set-point by one
    more step, within 2 % (measured 1.1 % after 20 s)."""
    runner = runners.RUNNERS[tool]
    r = tool_or_skip(lambda: runner.run(path_ssp, "circle", stop_time=PATH_STOP))
    ours = master(path_ssp, "circle", stop_time=PATH_STOP, algorithm=runner.step_order)
    tolerance = same_order_tolerance(tool, "circle")
    pos = final_position(r)
    assert np.linalg.norm(pos - final_position(ours)) < tolerance * np.linalg.norm(pos)


def test_jacobi_approaches_the_converged_result_as_h_shrinks(ssp_path, runs):
    reference = final_position(master(ssp_path, "closed_loop", step_size=0.0025))
    err = {h: np.linalg.norm(final_position(master(ssp_path, "closed_loop", step_size=h,
                                                   algorithm="jacobi")) - reference)
           for h in (0.01, 0.005)}
    err_gs = np.linalg.norm(final_position(runs["closed_loop"]["master"]) - reference)
    assert err[0.005] < 0.85 * err[0.01]
    assert err_gs < 0.2 * err[0.01]


def test_each_fmu_alone_in_libcosim_and_ecos(built):
    """Closed-form checks (see tests/*/test_fmu.py): the sliding plant's speed after 1 s is
    v0 R(z)^100 (RK4 of e^{-c_t t}); the open-loop controller's u_1(1 s) is
    Kp alpha sin(omega) + Kd alpha omega cos(omega)."""
    z = -0.1 * 0.01
    expected_v = 0.8 * (1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) ** 100
    a, w = np.pi / 6, 3.0
    expected_u = 39.5789 * a * np.sin(w) + 9.1405 * a * w * np.cos(w)
    for run in (runners.run_fmu_in_libcosim, runners.run_fmu_in_ecos):
        plant = tool_or_skip(lambda run=run: run(built["plant"], ["w_x_dot"], {"w_x_dot_start": 0.8}))
        assert plant["w_x_dot"] == pytest.approx(expected_v, rel=1e-12)
        ctrl = tool_or_skip(lambda run=run: run(built["controller"], ["u[1]", "omega"],
                                                {"outer_loop": False}))
        assert ctrl["u[1]"] == pytest.approx(expected_u, rel=1e-10)
        assert ctrl["omega"] == 3.0


def test_each_fmu_alone_in_the_ecos_cli(built):
    """A non-Python host: a clean environment for the native FMUs (libpython preloaded for
    pythonfmu ones, runners.host_env)."""
    ctrl = tool_or_skip(lambda: runners.run_fmu_in_ecos_cli(built["controller"]))
    t = np.array(ctrl["time"])
    assert t[-1] == pytest.approx(1.0, abs=1e-9)
    plant = tool_or_skip(lambda: runners.run_fmu_in_ecos_cli(built["plant"]))
    np.testing.assert_allclose(plant["instance::w_x[REAL]"], 0.0, atol=0)   # at rest, u = 0


@pytest.mark.parametrize("tool", MATRIX_TOOLS)
def test_the_numpy_fallback_build_runs_in_every_tool_as_the_kernel_build(numpy_built, masters, tool):
    """Portability: with the numpy plant forced (``kernel="numpy"``, what a host
    that cannot load the kernel runs) every tool runs the closed loop and lands where the
    kernel build does in the project master (the two plants differ by round-off only)."""
    runner = runners.RUNNERS[tool]
    r = tool_or_skip(lambda: runner.run(numpy_built["ssp"], "closed_loop", stop_time=MATRIX_STOP))
    ours = masters["closed_loop", runner.step_order]
    scale = max(np.linalg.norm(final_position(ours)), 1.0)
    assert np.linalg.norm(final_position(r) - final_position(ours)) < same_order_tolerance(tool, "closed_loop") * scale
