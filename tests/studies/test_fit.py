"""Fitting the model to a recorded run (studies/fit.py, ``snake-cosim fit``), on synthetic records
the FMUs make with known parameters other than the defaults.

* noise-free: the parameters come back to 1e-6 relative from a start 30 % off;
* with Gaussian noise (1 cm on positions, 0.01 rad on angles), over 20 seeds, the true value
  lies within the reported 95 % interval at least 17 times (a check of the intervals);
* a record that cannot determine a combination is refused naming it, before the fit;
* a record sampled at other times than the archive's step: the model's output is interpolated;
* the pythonfmu flavour gives the same estimates to 1e-9;
* bad input: one line naming the file, column or parameter, exit 2, no result files.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cosim.system import as_system
from studies.fit import FitError, fit, record_run

COM = ["plant.w_x", "plant.w_y"]
JOINTS = [f"plant.phi[{i}]" for i in range(1, 6)]
VISCOUS = {"plant.c_t": 0.13, "plant.c_n": 7.0, "plant.m": 1.2}
#: starts 30 % off the truth, each within generous bounds
VISCOUS_SPECS = ["plant.c_t=0.01:1:0.169", "plant.c_n=1:30:4.9", "plant.m=0.2:5:0.84"]


def make_record(ssp, pset, truth, columns, path, stop=None, times=None, noise=None, seed=0):
    """studies.fit.record_run: the run of ``pset`` with ``truth`` as a CSV of ``columns``."""
    return record_run(ssp, pset, truth, columns, path, stop, times, noise, seed)


def relative_errors(result, truth):
    return np.abs(result.estimates / np.array([truth[n] for n in result.names]) - 1.0)


def test_viscous_friction_and_mass_come_back_from_a_closed_loop_record(ssp_path, tmp_path):
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv")
    result = fit(ssp_path, rec, VISCOUS_SPECS, "closed_loop")
    assert result.converged
    assert np.max(relative_errors(result, VISCOUS)) < 1e-6
    assert result.identifiability["ok"] and result.identifiability["rank"] == 3


def test_coulomb_friction_and_one_links_mass_come_back(ssp_path, tmp_path):
    truth = {"plant.mu_t": 0.13, "plant.mu_n": 0.4, "plant.m[3]": 1.3}
    rec = make_record(ssp_path, "coulomb_gait", truth, COM + JOINTS, tmp_path / "r.csv", stop=10.0)
    result = fit(ssp_path, rec, ["plant.mu_t=0.01:1:0.169", "plant.mu_n=0.05:3:0.28", "plant.m[3]=0.2:5:0.91"],
                 "coulomb_gait")
    assert np.max(relative_errors(result, truth)) < 1e-6


def test_a_record_at_other_times_is_met_by_the_interpolated_model(ssp_path, tmp_path):
    """Samples every 37 ms from 0.013 s (never on the archive's 10 ms grid): the record is used
    as it is, the model interpolated at its times (linearly: 2nd-order error in the step,
    so the estimates land within 1e-3, not exactly)."""
    times = np.arange(0.013, 20.0, 0.037)
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv", times=times)
    result = fit(ssp_path, rec, VISCOUS_SPECS, "closed_loop")
    assert np.max(relative_errors(result, VISCOUS)) < 1e-3
    assert len(result.record.time) == len(times)


#: the coverage case (docs/fitting.md): the straight gait on c_t = 0.13, c_n = 7.5, the centre of
#: mass, a link's angle and a joint's sampled every 0.07 s with 2 mm and 2 mrad of noise; c_t
#: and c_n fitted from the straight_gait set's
COVERAGE_TRUTH = {"plant.c_t": 0.13, "plant.c_n": 7.5}
COVERAGE_NOISE = {"plant.w_x": 0.002, "plant.w_y": 0.002, "plant.theta[1]": 0.002, "plant.phi[2]": 0.002}
COVERAGE_DRAWS = 40
#: the 99 % binomial band of the count of 40 intervals of 95 % that hold the truth: 34 or more
#: (P(X <= 33) = 0.005 for X ~ B(40, 0.95); the 67 % and 83 % seen before the re-weighting are
#: 27 and 33 of 40)
COVERAGE_LEAST = 34


@pytest.mark.slow
def test_the_95_percent_intervals_hold_the_truth_within_the_binomial_band_over_40_noise_draws(ssp_path, tmp_path):
    """Repeated-sampling coverage: 40 records of 10 s, each with its own noise draw; each
    parameter's 95 % interval holds the truth in at least 34 of them (the band above), and the
    estimates' spread is the reported standard error's (their ratio within 0.7..1.4: the
    sample standard deviation of 40 draws is within 25 % of the truth at 2.9 sigma). Before the
    estimate was re-weighted by the noise, this case covered 57 % and 83 % (20 s records),
    the spread 2.2 and 1.4 times the standard error."""
    from scipy.stats import binom
    assert binom.cdf(COVERAGE_LEAST - 1, COVERAGE_DRAWS, 0.95) < 0.005 < binom.cdf(COVERAGE_LEAST, COVERAGE_DRAWS, 0.95)
    times = np.arange(0.0, 10.0 + 1e-9, 0.07)
    estimates, errors, covered = [], [], np.zeros(2, int)
    for seed in range(COVERAGE_DRAWS):
        rec = make_record(ssp_path, "straight_gait", COVERAGE_TRUTH, list(COVERAGE_NOISE), tmp_path / f"r{seed}.csv",
                          times=times, noise=COVERAGE_NOISE, seed=seed)
        result = fit(ssp_path, rec, ["plant.c_t=0.01:1:0.1", "plant.c_n=1:30:10"], "straight_gait")
        truth = np.array([COVERAGE_TRUTH[n] for n in result.names])
        lo, hi = result.interval().T
        covered += (lo <= truth) & (truth <= hi)
        estimates.append(result.estimates)
        errors.append(result.standard_errors)
        assert result.reweightings >= 1 and max(result.last_change) < 0.01      # settled: far below its precision
    ratio = np.std(estimates, axis=0, ddof=1) / np.mean(errors, axis=0)
    assert np.all(covered >= COVERAGE_LEAST), covered
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


def test_what_the_record_cannot_determine_is_named_before_the_fit(ssp_path, tmp_path):
    """Isotropic ground, no pegs, only the centre of mass: it stays put whatever the common
    value of c_t = c_n (eq. 5), while their difference would move it; the check names c_t + c_n."""
    rec = make_record(ssp_path, "straight_gait", {"plant.c_t": 1.0, "plant.c_n": 1.0}, COM, tmp_path / "r.csv",
                      stop=5.0)
    with pytest.raises(FitError, match=r"cannot determine plant\.c_t \+ plant\.c_n .*condition number"):
        fit(ssp_path, rec, ["plant.c_t=0.1:5:1.3", "plant.c_n=0.1:5:1.3"], "straight_gait")


@pytest.mark.slow
def test_the_pythonfmu_flavour_gives_the_same_estimates(built, tmp_path):
    if built["flavour"] != "native":
        pytest.skip("no native build here")
    rec = make_record(built["ssp"], "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv", stop=5.0)
    native = fit(built["ssp"], rec, VISCOUS_SPECS, "closed_loop")
    python = fit(built["pythonfmu_ssp"], rec, VISCOUS_SPECS, "closed_loop")
    assert np.max(np.abs(python.estimates / native.estimates - 1.0)) < 1e-9


def test_the_cli_writes_the_estimates_the_figure_and_a_set_the_archive_takes(ssp_path, tmp_path):
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv", stop=5.0)
    out = tmp_path / "fit"
    done = subprocess.run([sys.executable, "-m", "snake_cli", "fit", str(ssp_path), "--record", str(rec),
                           "--set", "closed_loop", *sum((["--param", s] for s in VISCOUS_SPECS), []),
                           "--out", str(out), "--workers", "2"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "fit.json").read_text())
    assert np.allclose(data["estimates"], [VISCOUS[n] for n in data["parameters"]], rtol=1e-6)
    assert data["wall_s"] > 0 and data["reweightings"] >= 1 and len(data["last_change_in_standard_errors"]) == 3
    assert (out / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "no .meta.json: the archive's units assumed" in (out / "fit.md").read_text()
    from lxml import etree
    ssv = etree.parse(str(out / "fit.ssv"))
    values = {p.get("name"): p[0].get("value") for p in ssv.getroot().iter("{*}Parameter")}
    assert float(values["plant.c_n[4]"]) == pytest.approx(7.0, rel=1e-6)


def _cli(args):
    """``snake-cosim fit ARGS`` in this process (snake_cli.main.main, what the console script
    calls): its exit code and what it printed. An interpreter's start-up per case would cost
    more than the case; the test above runs the command as a process."""
    import contextlib
    import io
    from types import SimpleNamespace

    from snake_cli.main import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(["fit", *args])
        except SystemExit as stop:                  # argparse's refusals
            code = stop.code
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


@pytest.mark.parametrize("case,said", [
    ("no_time", "the first column must be 'time'"),
    ("decreasing", "time must increase from row to row"),
    ("nan", "r.csv, line 2, column 2 (plant.w_x): 'nan' is not a finite number"),
    ("units", "column 'plant.w_x' is in 'mm', the archive's in 'm'"),
    ("beyond", "beyond the run's 0..20 s"),
    ("input", "parameter 'plant.u': no such parameter"),
    ("output", "column 'controller.Kp_phi' is not an output"),
    ("inert", "plant.mu_t[1]=0.1 would have no effect"),
    ("bounds", "lower bound 1.0 must be below the upper 0.5"),
    ("start", "start 3.0 is outside its bounds"),
    ("unconverged", "the fit did not converge: stopped at the"),
    ("budget", "--max-evaluations 4: a fit of 1 parameter takes at least 5 model runs"),
])
def test_bad_input_is_one_line_naming_it_exit_2_and_no_result_files(ssp_path, tmp_path, case, said):
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM, tmp_path / "r.csv", stop=3.0)
    text = rec.read_text().splitlines()
    param = ["--param", "plant.c_t=0.01:1:0.169"]
    if case == "no_time":
        rec.write_text("\n".join([text[0].replace("time", "t")] + text[1:]) + "\n")
    elif case == "decreasing":
        rec.write_text("\n".join([text[0], text[2], text[1]] + text[3:]) + "\n")
    elif case == "nan":
        rec.write_text("\n".join([text[0], text[1].split(",")[0] + ",nan," + text[1].split(",")[2]] + text[2:]) + "\n")
    elif case == "units":
        rec.with_suffix(".meta.json").write_text(json.dumps({"units": {"plant.w_x": "mm"}}))
    elif case == "beyond":
        rec.write_text("\n".join(text + ["25.0,0,0"]) + "\n")
    elif case == "output":
        rec.write_text("\n".join([text[0] + ",controller.Kp_phi"] + [t + ",1" for t in text[1:]]) + "\n")
    param = {"input": ["--param", "plant.u=0:1"], "inert": ["--param", "plant.mu_t=0.01:1:0.1"],
             "bounds": ["--param", "plant.c_t=1:0.5"], "start": ["--param", "plant.c_t=0.01:1:3"]}.get(case, param)
    out = tmp_path / "fit"
    args = [str(ssp_path), "--record", str(rec), "--set", "closed_loop", *param, "--out", str(out)]
    done = _cli(args + {"unconverged": ["--max-evaluations", "7"], "budget": ["--max-evaluations", "4"]}.get(case, []))
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and said in lines[0], lines
    assert not out.exists()


def test_a_model_that_blows_up_at_a_trial_point_is_a_failed_evaluation(ssp_path, tmp_path):
    """Bounds that reach a joint gain past the sampled loop's stability: the run there fails
    (SimulationError inside) and comes back as None, not an exception, and its residual is
    FAILED_RESIDUAL in every sample, so that the optimiser sees a point far worse than any
    other (it runs no fit: the optimiser's backing off is scipy's)."""
    from studies.fit import FAILED_RESIDUAL, Problem, model_outputs, parse_parameters, weighted
    system = as_system(ssp_path)
    params = parse_parameters(system, "closed_loop", ["controller.Kd_phi=1:1e9:9.1405"])
    problem = Problem(str(system.path), "closed_loop", tuple(params), np.array([0.0, 1.0]), ("plant.w_x",), 1.0)
    assert model_outputs(problem, np.array([1e9])) is None           # blows up: no crash, None
    assert np.all(weighted(None, np.zeros((2, 1)), np.ones(1)) == FAILED_RESIDUAL)
    assert model_outputs(problem, np.array([9.1405])) is not None


def test_a_fit_worker_that_dies_is_one_error_not_a_traceback():
    """The fit's workers are the sweep's kind (spawned, dying with the process): one that dies
    (what an FMU that crashes its host does) ends the fit with a SimulationError, the command's
    one line and exit 2."""
    from concurrent.futures import wait

    from cosim.instance import SimulationError
    from studies.fit import Evaluator
    from studies.sweep.pool import LocalPool
    with LocalPool(1) as pool:
        wait([pool.submit("os", "_exit", 3)])
        with pytest.raises(SimulationError, match="a fit worker process died .* --workers 1"):
            Evaluator(None, pool=pool.executor)([np.ones(2), np.ones(2)])


@pytest.mark.parametrize("budget", [13, 20, 400])
def test_max_evaluations_counts_every_model_run_the_jacobians_included(ssp_path, tmp_path, monkeypatch, budget):
    """Every run of the model (counted where it happens: each call of the run behind the
    evaluator and the estimate's own run) is within the budget, and the fit reports that count;
    a budget too small to converge stops the fit, unconverged, saying so."""
    import studies.fit as fit_module
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM, tmp_path / "r.csv", stop=3.0)
    runs = []
    real = fit_module._outputs_and_warnings
    monkeypatch.setattr(fit_module, "_outputs_and_warnings", lambda problem, x: (runs.append(1), real(problem, x))[1])
    result = fit(ssp_path, rec, VISCOUS_SPECS, "closed_loop", max_evaluations=budget)
    assert len(runs) == result.evaluations <= budget
    if budget < 50:             # 3 parameters: the check's 6, each Jacobian 6, the result's 7
        assert not result.converged and f"--max-evaluations {budget}" in result.message
    else:
        assert result.converged and len(runs) > 30


def test_given_sigmas_weigh_the_residuals_and_scale_the_standard_errors(ssp_path, tmp_path):
    """--sigma COLUMN=VALUE: the residuals are divided by it, so the covariance (J^T J)^-1 of
    the weighted residuals, and with it each standard error, scales with it: doubling every
    sigma doubles every standard error (to the finite differences' round-off), and the result
    reports the sigmas as given, not estimated."""
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv", stop=3.0)
    one = fit(ssp_path, rec, VISCOUS_SPECS, "closed_loop", sigmas={c: 0.01 for c in COM + JOINTS})
    two = fit(ssp_path, rec, VISCOUS_SPECS, "closed_loop", sigmas={c: 0.02 for c in COM + JOINTS})
    assert one.converged and two.converged
    assert one.sigma == {c: 0.01 for c in COM + JOINTS} and two.sigma == {c: 0.02 for c in COM + JOINTS}
    np.testing.assert_allclose(two.standard_errors / one.standard_errors, 2.0, rtol=1e-6)
    np.testing.assert_allclose(two.estimates, one.estimates, rtol=1e-8)


def test_the_cli_passes_sigma_to_the_fit_and_refuses_a_bad_one(ssp_path, tmp_path):
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM, tmp_path / "r.csv", stop=3.0)
    base = [str(ssp_path), "--record", str(rec), "--set", "closed_loop", "--param", "plant.c_t=0.01:1:0.169"]
    done = _cli([*base, "--sigma", "plant.w_x=0.25", "--out", str(tmp_path / "fit")])
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "fit" / "fit.json").read_text())["sigma"]["plant.w_x"] == 0.25
    bad = _cli([*base, "--sigma", "plant.w_x", "--out", str(tmp_path / "bad")])
    assert bad.returncode == 2 and "--sigma 'plant.w_x': give COLUMN=VALUE" in bad.stderr
    assert not (tmp_path / "bad").exists()


def test_force_fits_what_the_record_cannot_determine_and_says_so(ssp_path, tmp_path):
    """The record that cannot separate c_t from c_n (above): refused without --force; with it
    the fit runs and its result carries the failed identifiability check."""
    rec = make_record(ssp_path, "straight_gait", {"plant.c_t": 1.0, "plant.c_n": 1.0}, COM, tmp_path / "r.csv",
                      stop=5.0)
    specs = ["plant.c_t=0.1:5:1.3", "plant.c_n=0.1:5:1.3"]
    result = fit(ssp_path, rec, specs, "straight_gait", force=True, max_evaluations=60)
    assert not result.identifiability["ok"] and "plant.c_t + plant.c_n" in result.identifiability["combination"]
    assert len(result.estimates) == 2 and np.all(np.isfinite(result.estimates))
    params = sum((["--param", s] for s in specs), [])
    done = _cli([str(ssp_path), "--record", str(rec), "--set", "straight_gait", *params, "--force",
                 "--max-evaluations", "60", "--out", str(tmp_path / "fit")])
    assert "cannot determine" not in done.stderr


def test_the_horizons_double_from_the_first_to_the_records_end():
    from studies.fit import FIRST_HORIZON, horizons
    assert horizons(np.linspace(0.0, 20.0, 2001)) == [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 20.0]
    assert horizons(np.linspace(1.0, 3.0, 201)) == [1.5, 2.0, 3.0]
    assert horizons(np.linspace(0.0, 0.3, 31)) == [0.3] and FIRST_HORIZON == 0.5


@pytest.mark.slow
def test_the_continuation_reaches_the_truth_where_one_horizon_ends_in_another_minimum(ssp_path, tmp_path,
                                                                                    monkeypatch):
    """A 6 s closed-loop record, a start 50 % off: the horizons 0.5, 1, 2, 4, 6 s lead to the
    truth (1e-6) within 150 model runs; the whole record at once, with the same budget, ends far
    from it (a gait out of phase: a local minimum)."""
    import studies.fit as fit_module
    rec = make_record(ssp_path, "closed_loop", VISCOUS, COM + JOINTS, tmp_path / "r.csv", stop=6.0)
    far = ["plant.c_t=0.01:1:0.195", "plant.c_n=1:30:3.5", "plant.m=0.2:5:0.6"]
    staged = fit(ssp_path, rec, far, "closed_loop", max_evaluations=150)
    assert staged.converged and np.max(relative_errors(staged, VISCOUS)) < 1e-6
    monkeypatch.setattr(fit_module, "horizons", lambda t: [float(t[-1])])
    at_once = fit(ssp_path, rec, far, "closed_loop", max_evaluations=150)
    assert np.max(relative_errors(at_once, VISCOUS)) > 0.1


def test_an_estimate_on_its_bound_warns_and_its_interval_is_marked_not_valid(ssp_path, tmp_path):
    """The truth c_t = 0.13 lies below the bounds [0.2, 1]: the estimate sits on 0.2, the fit
    warns naming the parameter and the bound, and fit.md's interval says it is not valid."""
    from studies.fit import summary_lines
    rec = make_record(ssp_path, "closed_loop", {"plant.c_t": 0.13}, COM, tmp_path / "r.csv", stop=3.0)
    with pytest.warns(UserWarning, match=r"plant\.c_t = 0\.2 sits on its lower bound"):
        result = fit(ssp_path, rec, ["plant.c_t=0.2:1:0.5"], "closed_loop")
    assert result.at_bound == {"plant.c_t": "lower"} and result.estimates[0] == pytest.approx(0.2, abs=1e-12)
    assert "| not valid: at its lower bound |" in "\n".join(summary_lines(result))


@pytest.mark.parametrize("x,lower,upper,found", [
    (0.2, 0.2, 1.0, {"p": "lower"}), (1.0, 0.2, 1.0, {"p": "upper"}), (0.5, 0.2, 1.0, {}),
    (0.2 + 1e-10, 0.2, 1.0, {"p": "lower"}), (0.2 + 1e-6, 0.2, 1.0, {}), (5.0, 5.0, np.inf, {"p": "lower"}),
    (3.0, -np.inf, np.inf, {})])
def test_active_bounds_are_the_estimates_within_1e9_of_the_span_of_a_bound(x, lower, upper, found):
    from studies.fit import active_bounds
    assert active_bounds(["p"], np.array([x]), np.array([lower]), np.array([upper])) == found
