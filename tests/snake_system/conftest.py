"""Runs of the obstacle-aided system for the viewer's tests: both gaits in one field, written
with their metadata (12 s: the scrub to t = 10 s of the browser tests lies inside)."""
from __future__ import annotations

import pytest

#: the runs' length [s]
STOP = 12.0


@pytest.fixture(scope="session")
def gait_runs(obstacle_ssp, tmp_path_factory):
    """{"contact": CSV, "paper": CSV}: the contact-aware gait and the paper's in one field."""
    from cosim.master import simulate
    folder = tmp_path_factory.mktemp("viewer_runs")
    runs = {}
    for name, gait in (("contact", 1), ("paper", 0)):
        runs[name] = folder / f"{name}.csv"
        simulate(obstacle_ssp, "obstacle_aided", {"controller.gait_mode": gait}, stop_time=STOP,
                 output=runs[name])
    return runs
