"""What a fit's residuals say of its intervals: the covariance intervals assume independent
Gaussian noise per column with the sigma the fit used. Three checks, per column:

* **correlation**: the lag-1 autocorrelation r_1 = sum(e_k e_{k+1}) / sum(e_k^2) of the
  residuals e. Independent noise gives r_1 within +-1.96 / sqrt(N) (95 %) of 0; correlated
  residuals (a model-form error, a filtered sensor) make the intervals too narrow.
* **noise as stated** (where ``--sigma`` gives it): chi^2 = sum(e_k^2) / sigma^2 on N - p / m
  degrees of freedom (the p parameters shared among the m columns); a p-value below
  CHI2_LEVEL says the model does not fit the record within the stated noise.
* **no noise**: a residual rms below EXACT_RELATIVE of the column's range is an exact model
  output; the standard errors are then the optimiser's precision, not statistics.
"""
from __future__ import annotations

import math

import numpy as np

#: the p-value below which the residuals are too large for the stated sigma
CHI2_LEVEL = 1e-3
#: residual rms / the column's range below which a record holds no noise
EXACT_RELATIVE = 1e-9


def lag1(e: np.ndarray) -> float:
    """The lag-1 autocorrelation of ``e`` about zero (0 where ``e`` is all zero)."""
    energy = float(e @ e)
    return float(e[:-1] @ e[1:]) / energy if energy > 0 else 0.0


def column_diagnostics(e: np.ndarray, values: np.ndarray, sigma: float | None, parameters: int,
                       columns: int) -> dict:
    """The checks of one column's residuals ``e`` (the record's ``values`` minus the fit)."""
    from scipy.stats import chi2
    n = len(e)
    rms = math.sqrt(float(e @ e) / n)
    span = float(np.ptp(values)) or max(float(np.max(np.abs(values))), 1.0)
    out = {"lag1": lag1(e), "lag1_limit": 1.96 / math.sqrt(n), "exact": rms <= EXACT_RELATIVE * span}
    out["correlated"] = not out["exact"] and abs(out["lag1"]) > out["lag1_limit"]
    if sigma is not None:
        dof = max(n - parameters / columns, 1.0)
        statistic = float(e @ e) / sigma ** 2
        out |= {"chi2": statistic, "dof": dof, "chi2_p": float(chi2.sf(statistic, dof))}
        out["above_sigma"] = out["chi2_p"] < CHI2_LEVEL
    return out


def diagnostics(residuals: np.ndarray, data: np.ndarray, names: list, given: dict, parameters: int) -> dict:
    """{column: its checks} of the residuals (rows: samples, columns: the record's columns)."""
    m = residuals.shape[1]
    return {c: column_diagnostics(residuals[:, j], data[:, j], given.get(c), parameters, m)
            for j, c in enumerate(names)}


def notes(found: dict) -> list[str]:
    """What the checks say, as the fit's notes (and warnings)."""
    said = []
    for c, d in found.items():
        if d["exact"]:
            said.append(f"{c} holds no noise (an exact model output): its standard errors are the optimiser's "
                        "precision, and the intervals are not statistics")
        elif d["correlated"]:
            said.append(f"the residuals of {c} are correlated (lag-1 autocorrelation {d['lag1']:.3f}, beyond "
                        f"+-{d['lag1_limit']:.3f} for independent noise): the intervals are too narrow (a model-form "
                        "error or a filtered sensor gives this)")
        if d.get("above_sigma"):
            said.append(f"the residuals of {c} are above its --sigma (chi2 = {d['chi2']:.4g} on {d['dof']:.0f} "
                        f"degrees of freedom, p = {d['chi2_p']:.2g}): the model does not fit the record within "
                        "the stated noise")
    return said
