"""The fit's checks of its residuals (studies/fit_diagnostics.py): correlated residuals are
found and said to make the intervals too narrow, residuals above a given sigma fail the chi^2
test, and a record without noise is said to hold none."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.results import read_csv, write_csv
from studies.fit import fit, record_run, write_outputs
from studies.fit_diagnostics import lag1

TRUTH = {"plant.c_t": 0.13, "plant.c_n": 7.0}
SPECS = ["plant.c_t=0.01:1:0.169", "plant.c_n=1:30:4.9"]
COLUMNS = ["plant.w_x", "plant.w_y", "plant.phi[2]"]
STOP = 8.0


def test_the_lag1_autocorrelation_of_white_noise_stays_in_its_band_as_often_as_promised():
    """Over 400 seeded white draws of 800 samples the band +-1.96/sqrt(N) holds 95 %: the
    count outside lies in the 99.9 % binomial range of 400 trials at p = 0.05 (7..35)."""
    from scipy.stats import binom
    rng = np.random.default_rng(1)
    outside = sum(abs(lag1(rng.normal(size=800))) > 1.96 / math.sqrt(800) for _ in range(400))
    low, high = binom.ppf(0.0005, 400, 0.05), binom.ppf(0.9995, 400, 0.05)
    assert low <= outside <= high


def test_the_lag1_autocorrelation_of_an_ar1_series_is_its_coefficient():
    rng = np.random.default_rng(2)
    e = np.zeros(20000)
    for k in range(1, len(e)):
        e[k] = 0.8 * e[k - 1] + rng.normal()
    assert lag1(e) == pytest.approx(0.8, abs=3 / math.sqrt(len(e)))


def ar1_record(ssp, path, sigma, phi, seed=0):
    """A record of COLUMNS with AR(1) noise of coefficient ``phi`` and stationary std ``sigma``."""
    record_run(ssp, "closed_loop", TRUTH, COLUMNS, path, STOP)
    r = read_csv(path)
    rng = np.random.default_rng(seed)
    for c in COLUMNS:
        e = np.zeros(len(r))
        e[0] = rng.normal(0, sigma)
        for k in range(1, len(e)):
            e[k] = phi * e[k - 1] + rng.normal(0, sigma * math.sqrt(1 - phi ** 2))
        r[c] = r[c] + e
    return write_csv(r, path)


def test_correlated_residuals_are_found_and_said_to_make_the_intervals_too_narrow(ssp_path, tmp_path):
    rec = ar1_record(ssp_path, tmp_path / "r.csv", sigma=0.005, phi=0.9)
    with pytest.warns(UserWarning, match="correlated"):
        result = fit(ssp_path, rec, SPECS, "closed_loop")
    assert all(result.diagnostics[c]["correlated"] for c in COLUMNS)
    assert any("intervals are too narrow" in n for n in result.record.notes)
    write_outputs(result, tmp_path / "out")
    saved = json.loads((tmp_path / "out" / "fit.json").read_text())["residual_diagnostics"]
    assert saved["plant.w_x"]["lag1"] == pytest.approx(result.diagnostics["plant.w_x"]["lag1"])
    assert "lag-1 autocorrelation" in (tmp_path / "out" / "fit.md").read_text()


def test_residuals_above_the_given_sigma_fail_the_chi2_test(ssp_path, tmp_path):
    rec = record_run(ssp_path, "closed_loop", TRUTH, COLUMNS, tmp_path / "r.csv", STOP,
                     noise=dict.fromkeys(COLUMNS, 0.005), seed=3)
    stated = dict.fromkeys(COLUMNS, 0.0005)                       # ten times too small
    with pytest.warns(UserWarning, match="within the stated noise"):
        result = fit(ssp_path, rec, SPECS, "closed_loop", sigmas=stated)
    assert all(result.diagnostics[c]["above_sigma"] for c in COLUMNS)
    right = fit(ssp_path, rec, SPECS, "closed_loop", sigmas=dict.fromkeys(COLUMNS, 0.005))
    assert not any(right.diagnostics[c]["above_sigma"] for c in COLUMNS)


def test_a_record_without_noise_is_said_to_hold_none(ssp_path, tmp_path):
    rec = record_run(ssp_path, "closed_loop", TRUTH, COLUMNS, tmp_path / "r.csv", STOP)
    with pytest.warns(UserWarning, match="holds no noise"):
        result = fit(ssp_path, rec, SPECS, "closed_loop")
    assert all(result.diagnostics[c]["exact"] and not result.diagnostics[c]["correlated"] for c in COLUMNS)
