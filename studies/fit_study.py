"""The report's fit section and the docs' worked example (docs/fitting.md): a closed-loop run
on ground the model does not know (c_t = 0.15, c_n = 6.5 1/s instead of the paper's 0.1 and 10),
recorded with sensor noise (1 cm on the centre of mass, 0.01 rad on the joint angles), then
c_t, c_n and the link mass fitted from the paper's values (studies/fit.py)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .fit import figure, fit, record_run, summary_lines

UNKNOWN = {"plant.c_t": 0.15, "plant.c_n": 6.5, "plant.m": 1.0}
SPECS = ["plant.c_t=0.01:1:0.1", "plant.c_n=1:30:10", "plant.m=0.2:5:1.2"]
NOISE = {"plant.w_x": 0.01, "plant.w_y": 0.01, **{f"plant.phi[{i}]": 0.01 for i in range(1, 6)}}


def recorded_run(ssp, path: Path, seed: int = 1) -> Path:
    """The "real robot": closed_loop on the unknown ground, sampled every 0.05 s, with noise."""
    return record_run(ssp, "closed_loop", UNKNOWN, list(NOISE), path, times=np.arange(0.0, 20.0 + 1e-9, 0.05),
                      noise=NOISE, seed=seed)


def fit_section(ssp, out) -> tuple[list, str]:
    """The worked example's estimates (against the truth), intervals and figure."""
    out = Path(out)
    with tempfile.TemporaryDirectory() as tmp:
        result = fit(ssp, recorded_run(ssp, Path(tmp) / "record.csv"), SPECS, "closed_loop")
    files = [figure(result, out / "fit.png")]
    truth = [UNKNOWN[n] for n in result.names]
    inside = sum(lo <= x <= hi for x, (lo, hi) in zip(truth, result.interval()))
    text = ["", "## Fitting the model to a recorded run", "",
            "A closed-loop run on ground the model does not know (c_t = 0.15, c_n = 6.5 1/s), recorded "
            "every 0.05 s with 1 cm of noise on the centre of mass and 0.01 rad on the joint angles; "
            "`snake-cosim fit` from the paper's c_t = 0.1, c_n = 10 and a mass guessed 20 % high "
            f"(1.2 kg; docs/fitting.md). Truth: {', '.join(f'{n} = {UNKNOWN[n]:g}' for n in result.names)}; "
            f"{inside} of {len(truth)} inside their 95 % intervals.", "",
            *summary_lines(result), "", "![fit](fit.png)", ""]
    return files, "\n".join(text)


#: the coverage case (docs/fitting.md): the straight gait on c_t = 0.13, c_n = 7.5, the centre of
#: mass, a link's angle and a joint's sampled every 0.07 s over 20 s with 2 mm and 2 mrad of
#: noise; c_t and c_n fitted from the straight_gait set's values
COVERAGE_TRUTH = {"plant.c_t": 0.13, "plant.c_n": 7.5}
COVERAGE_NOISE = {"plant.w_x": 0.002, "plant.w_y": 0.002, "plant.theta[1]": 0.002, "plant.phi[2]": 0.002}
COVERAGE_SPECS = ["plant.c_t=0.01:1:0.1", "plant.c_n=1:30:10"]


def coverage(ssp, draws: int = 30, stop: float = 20.0, reweight: bool = True) -> dict:
    """Repeated-sampling coverage of the coverage case: per parameter, the fraction of ``draws``
    noise draws (seeds 0, 1, ...) whose 95 % interval holds the truth, and the estimates'
    standard deviation over the mean reported standard error. ``reweight`` False: the fit
    without its re-weighting (its ablation)."""
    times = np.arange(0.0, stop + 1e-9, 0.07)
    estimates, errors, inside = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(draws):
            path = record_run(ssp, "straight_gait", COVERAGE_TRUTH, list(COVERAGE_NOISE), Path(tmp) / f"r{seed}.csv",
                              times=times, noise=COVERAGE_NOISE, seed=seed)
            result = fit(ssp, path, COVERAGE_SPECS, "straight_gait", reweight=reweight)
            truth = np.array([COVERAGE_TRUTH[n] for n in result.names])
            lo, hi = result.interval().T
            inside.append((lo <= truth) & (truth <= hi))
            estimates.append(result.estimates)
            errors.append(result.standard_errors)
    scatter = np.std(estimates, axis=0, ddof=1) / np.mean(errors, axis=0)
    return {name.split(".")[1]: {"coverage": float(np.mean(inside, axis=0)[k]), "scatter": float(scatter[k])}
            for k, name in enumerate(COVERAGE_TRUTH)}
