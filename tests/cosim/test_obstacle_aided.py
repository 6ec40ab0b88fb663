"""obstacle_aided.ssp: the contact forces wired to the controller, the physics the gait cannot
escape (no pegs, no motion on isotropic ground), and what it does among its field's pegs.

Both flavours are bit for bit the same over the whole 60 s (tests/fmu_framework/test_native.py)
and every tool runs both sets (tests/cosim/test_cross_tool.py); the ten fields, the lattices and
the targets are the report's (studies/obstacles.py, make report)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from cosim.master import simulate
from cosim.notices import SimulationWarning
from cosim.system import as_system
from ssp.wiring import CONTACT_SIGNALS
from studies.obstacles import TARGET_SPEED, locomotion_metrics


def test_the_archive_carries_the_contact_forces_and_system_ssp_does_not(obstacle_ssp, ssp_path):
    wired = {(a, b, c, d) for a, b, c, d in as_system(obstacle_ssp).connections}
    for key in CONTACT_SIGNALS:
        for i in range(1, 7):
            assert ("plant", f"{key}[{i}]", "controller", f"{key}[{i}]") in wired
    assert not [c for c in as_system(ssp_path).connections if c[1].startswith("contact_force")]
    assert as_system(obstacle_ssp).default_set == "obstacle_aided"


@pytest.mark.parametrize("pset", ["obstacle_aided", "obstacle_paper_gait"])
def test_without_pegs_no_gait_moves_the_centre_of_mass_on_isotropic_ground(obstacle_ssp, pset):
    """Eq. (5) with c_t = c_n: the ground's force on the snake is -c m_total w_dot, so with no
    external contact w_dot decays from 0 and stays 0: the gait cannot cheat. The bound is the
    integrator's round-off over 20 s of undulation (the joints' own motion is metres)."""
    r = simulate(obstacle_ssp, pset, start_values={"plant.field_spacing": 0.0}, stop_time=20.0)
    assert np.max(np.hypot(r["plant.w_x"], r["plant.w_y"])) < 1e-9
    assert np.max(np.abs(r["plant.phi[3]"])) > 0.3           # while the body undulates


@pytest.mark.slow
def test_among_its_fields_pegs_the_contact_gait_moves_and_the_papers_does_not(obstacle_ssp):
    """The set's own field (seed 1): the contact gait over 60 s past the issue's 0.2 m/s, the
    paper's open-loop gait (30 s) not even a tenth of that; no run warns (the contact forces are connected,
    the sampled joint loop within its bound)."""
    mass = 6.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", SimulationWarning)
        contact = locomotion_metrics(simulate(obstacle_ssp, "obstacle_aided"), mass)
        paper = locomotion_metrics(simulate(obstacle_ssp, "obstacle_paper_gait", stop_time=30.0), mass)
    assert contact["mean_v"] >= TARGET_SPEED
    assert abs(paper["mean_v"]) < 0.1 * TARGET_SPEED
    assert contact["jammed"] < paper["jammed"]


@pytest.mark.parametrize("value,said", [
    ("plant.field_seed=1.5", "plant.field_seed=1.5 is not an integer"),
    ("plant.field_spacing=-1", "plant.field_spacing=-1.0 is invalid"),
    ("plant.field_spacing=0.5", "field_spacing=0.5 over x [-20.0, 40.0], y [-10.0, 10.0] is too dense"),
    ("plant.field_r=0", "field_r=0.0 is invalid"),
    ("plant.field_x_max=-30", "field region x [-20.0, -30.0], y [-10.0, 10.0] is invalid: it is empty"),
    ("controller.gait_mode=7", "controller.gait_mode=7.0 is invalid: it must be <= 1"),
])
def test_a_field_or_gait_that_cannot_be_is_one_line_and_exit_2(obstacle_ssp, value, said):
    """The CLI's side of the bad-input table (docs/obstacles.md); the FMI side: test_field.py
    and test_contact_gait.py, in both flavours."""
    import subprocess
    import sys
    done = subprocess.run([sys.executable, "-m", "snake_cli", "run", str(obstacle_ssp), "--stop", "0.1",
                           "-v", value], capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and said in lines[0], lines
