"""make bench's limit (cosim/c_host/limit.c: both kernels in one C program, no FMI) computes the
paper's closed loop that the FMUs compute: a kernel signature that drifts from limit.c's call
fails here, not only in the benchmark."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from cosim.master import simulate
from studies.bench.routes import kernel_limit


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler: the benchmark has no limit row")
def test_the_limit_lands_where_the_native_fmus_land(ssp_path):
    """The final centre of mass after 20 s, within 1e-9 m of the master's run with the native
    FMUs (the same kernels, the same RK4 steps; the master's exchange order is limit.c's)."""
    limit = kernel_limit(n_links=6, repeats=1)
    r = simulate(ssp_path, "closed_loop")
    assert np.allclose(limit["final_com"], [r["plant.w_x"][-1], r["plant.w_y"][-1]], rtol=0, atol=1e-9)
