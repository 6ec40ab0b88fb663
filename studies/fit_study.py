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
