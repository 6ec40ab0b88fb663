"""The ground scenarios of system.ssp: coulomb_gait, friction_patch, peg_field,
run through the FMUs by the project master."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cosim.master import SimulationError, simulate
from experiments.sets import COULOMB_MAX_STEP
from plant_fmu.snake_plant.ground import FRICTION_LAW_TABLE


def final_position(r):
    return np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])


def late_mean(r, key, seconds=10.0):
    t = r["time"]
    return float(r[key][t >= t[-1] - seconds].mean())


def test_the_serpentine_gait_moves_forward_on_coulomb_ground(ssp_path):
    r = simulate(ssp_path, "coulomb_gait")
    assert r["plant.w_x"][-1] > 1.0 and abs(r["plant.w_y"][-1]) < 0.2 * r["plant.w_x"][-1]
    assert late_mean(r, "plant.v") > 0.05


def test_coulomb_gait_converges_as_max_step_halves(ssp_path):
    """With RK4 (integrator = 0) the default v_eps = 0.01 m/s needs max_step <= 2 ms (set: 1
    ms): the final position over 10 s moves by 3e-5 (4 ms -> 0.5 ms), 5e-6 (2 ms), 1e-6 (1 ms),
    relative. (The default dopri5 needs no such choice: tests/plant_fmu/test_integrator.py.)"""
    pos = {ms: final_position(simulate(ssp_path, "coulomb_gait", stop_time=10.0,
                                       start_values={"plant.max_step": ms, "plant.integrator": 0}))
           for ms in (0.004, 0.002, 0.001, 0.0005)}
    err = {ms: np.linalg.norm(pos[ms] - pos[0.0005]) / np.linalg.norm(pos[0.0005])
           for ms in (0.004, 0.002, 0.001)}
    assert err[0.001] < err[0.002] < err[0.004] < 1e-4
    assert err[COULOMB_MAX_STEP] < 1e-5


def test_the_speed_loop_answers_the_patch(ssp_path):
    """Past x = 6 m the ground has 2.5x less normal and 4x more tangential friction: the speed
    loop raises the gait frequency to hold v* (omega 0.5 rad/s above the open ground's) and
    the speed stays within 15 % of v*."""
    patch = simulate(ssp_path, "friction_patch")
    plain = simulate(ssp_path, "closed_loop", start_values={"plant.integrator": 1})  # the patch's
    crossed = patch["time"][np.argmax(patch["plant.w_x"] > 6.0)]
    assert 3.0 < crossed < 15.0
    assert late_mean(patch, "controller.omega", 5.0) > late_mean(plain, "controller.omega", 5.0) + 0.3
    assert late_mean(patch, "plant.v", 5.0) == pytest.approx(1.0, rel=0.15)
    before = patch["time"] < crossed
    np.testing.assert_array_equal(patch["plant.w_x"][before][:50], plain["plant.w_x"][before][:50])


def test_friction_patch_converges_as_the_step_halves(ssp_path):
    """Halving the communication step (10 -> 5 ms) moves the final centre of mass of the
    patch crossing by less than 0.5 %, as for the paper's closed loop."""
    a = final_position(simulate(ssp_path, "friction_patch"))
    b = final_position(simulate(ssp_path, "friction_patch", step_size=0.005))
    assert np.linalg.norm(a - b) < 0.005 * np.linalg.norm(b)


def test_isotropic_ground_gives_no_net_motion_in_open_space(ssp_path):
    """c_t = c_n: eq. (5) gives M w_ddot = -c M w_dot, so the centre of mass started at rest
    stays where it is, whatever the gait (to round-off)."""
    r = simulate(ssp_path, "peg_field", start_values={"plant.lattice_spacing": 0.0})
    assert np.abs(r["plant.w_x"]).max() < 1e-12 and np.abs(r["plant.w_y"]).max() < 1e-12
    assert r["plant.contact_count"].max() == 0


@pytest.mark.slow
def test_the_peg_field_is_pushed_against_and_converges_with_the_step(ssp_path):
    """Contacts happen; over 3 s (before the contact sequence makes paths sensitive to every
    digit) the link positions converge as the communication step halves (first order:
    measured 0.021, 0.014, 0.006 m against h = 1.25 ms)."""
    def links(h):
        r = simulate(ssp_path, "peg_field", step_size=h, stop_time=3.0)
        assert r["plant.contact_count"].max() >= 1
        return np.array([r[f"plant.{a}[{i}]"][-1] for a in "xy" for i in range(1, 7)])
    fine = links(0.00125)
    err = [np.abs(links(h) - fine).max() for h in (0.01, 0.005, 0.0025)]
    assert err[2] < err[1] < err[0] < 0.05


def test_pegs_out_of_reach_leave_the_paper_run_bit_identical(ssp_path):
    far = {"plant.peg_count": 1, "plant.peg_x[1]": 1e3, "plant.peg_y[1]": 1e3, "plant.peg_r[1]": 0.5}
    a, b = simulate(ssp_path, "straight_gait", start_values=far), simulate(ssp_path, "straight_gait")
    for name in b.dtype.names:
        np.testing.assert_array_equal(a[name], b[name])


@pytest.mark.parametrize("values,message", [
    ({"plant.mu_t[1]": -0.1}, "mu_t[1]=-0.1 is invalid: it must be >= 0.0"),
    ({"plant.v_eps": 0.0}, "v_eps=0.0 is invalid: it must be > 0.0"),
    ({"plant.peg_count": 1, "plant.peg_r[1]": -1.0}, "peg_r[1]=-1.0 is invalid: it must be >= 0.0"),
    ({"plant.contact_k": -5.0}, "contact_k=-5.0 is invalid: it must be >= 0.0"),
    ({"plant.patch_count": 5}, "patch_count=5.0 is invalid: it must be <= 4"),
    ({"plant.peg_count": 33}, "peg_count=33.0 is invalid: it must be <= 32"),
    # the first code past the friction-law table (ground.FRICTION_LAW_TABLE), refused by its bound
    ({"plant.friction_law": len(FRICTION_LAW_TABLE)},
     f"friction_law={float(len(FRICTION_LAW_TABLE))!r} is invalid: it must be <= {len(FRICTION_LAW_TABLE) - 1}"),
    ({"plant.patch_count": 1, "plant.patch_x_min[1]": 2.0, "plant.patch_x_max[1]": 1.0},
     "patch_x_min[1]=2.0 > patch_x_max[1]=1.0"),
])
def test_bad_ground_input_is_an_fmi_error_naming_it(ssp_path, values, message):
    """Refused naming the value: by the master before the run where the model description's
    bounds exclude it (ValueError), else by the FMU (SimulationError)."""
    with pytest.raises((SimulationError, ValueError), match=message.replace("[", r"\[").replace("]", r"\]")):
        simulate(ssp_path, "straight_gait", start_values=values, stop_time=0.1)


def test_bad_ground_input_is_one_line_in_the_cli(ssp_path):
    proc = subprocess.run([sys.executable, "-m", "ssp", "run", str(ssp_path), "--stop", "0.1",
                           "-v", "plant.patch_count=1", "-v", "plant.patch_y_min[1]=3",
                           "-v", "plant.patch_y_max[1]=-3"], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "patch_y_min[1]=3.0 > patch_y_max[1]=-3.0" in lines[0]


def test_a_contact_too_stiff_for_the_step_is_a_blow_up_error_not_nan(ssp_path):
    """With fixed-step RK4 (integrator = 0) a contact far too stiff for its sub-step blows up:
    the plant says so and the master keeps the finite rows."""
    with pytest.raises(SimulationError, match=r"numerical blow-up: state \S+=(nan|inf|-inf)") as info:
        simulate(ssp_path, "peg_field", start_values={"plant.contact_k": 1e12, "plant.integrator": 0},
                 stop_time=3.0)
    err = info.value
    assert err.component == "plant" and 0 < err.time < 3.0
    partial = err.partial
    assert len(partial) > 0
    assert all(np.isfinite(partial[name]).all() for name in partial.dtype.names)
