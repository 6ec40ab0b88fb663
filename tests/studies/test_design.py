"""Controller analysis and design (ssp.design): linearisation, margins, the tuned set."""
from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest

from cosim.master import simulate
from cosim.system import read_system
from experiments.sets import TUNED_GAINS
from plant_fmu.snake_plant import SnakeModel, SnakeParameters
from studies import design
from studies.report import closed_loop_metrics

PARAMS = SnakeParameters.uniform(6)


def test_linearisation_matches_finite_differences():
    A, B = design.linearize_straight(PARAMS)
    An, Bn = design.linearize_numerically(PARAMS)
    np.testing.assert_allclose(A, An, rtol=0, atol=1e-8 * np.abs(A).max())
    np.testing.assert_allclose(B, Bn, rtol=0, atol=1e-8 * np.abs(B).max())
    # non-uniform links too
    p = SnakeParameters(np.array([1, 2, 1, 3, 1.5]), np.array([0.5, 1, 1, 0.7, 1.2]),
                        np.full(5, 0.2), np.array([5, 10, 15, 10, 5.0]))
    np.testing.assert_allclose(design.linearize_straight(p)[0], design.linearize_numerically(p)[0],
                               rtol=0, atol=1e-7)


def test_linear_model_predicts_small_motions_of_the_nonlinear_one():
    """Torques eps * sin(3 t) from rest for 2 s: the snake is mirror-symmetric (theta -> -theta,
    u -> -u maps solutions to solutions), so phi is odd in eps and the first correction to the
    linear prediction is cubic: the relative error scales with eps^2 (halving eps divides it by
    4) and is tiny at eps = 0.01 N.m."""
    A, B = design.linearize_straight(PARAMS)
    model = SnakeModel(PARAMS)
    h, steps = 1e-3, 2000
    lin = ct.ss(A, B, np.eye(A.shape[0]), 0)

    def rel_error(eps):
        t = np.arange(steps + 1) * h
        u = eps * np.outer(np.sin(3 * t), np.arange(1, 6) / 5.0)
        q = model.initial_state()
        out = [q]
        for k in range(steps):
            q = model.step(q, u[k], h)
            out.append(q)
        nonlinear = model.D @ np.array(out)[:, :6].T
        linear = model.D @ ct.forced_response(ct.sample_system(lin, h, "zoh"), T=t, U=u.T).outputs[:6]
        return float(np.abs(nonlinear - linear).max() / np.abs(linear).max())

    e1, e2 = rel_error(0.01), rel_error(0.005)
    assert e1 < 1e-4
    assert 3.2 < float(e1 / e2) < 4.8


def test_margins_of_the_documented_textbook_plant():
    """python-control's documented example G = 1/(s^3 + 2 s^2 + s) = 1/(s (s+1)^2): the phase
    is -180 deg at w = 1 where |G| = 1/2 (gain margin 2); |G| = 1 at w^3 + w = 1, w = 0.6823,
    phase margin 90 - 2 atan(0.6823) = 21.39 deg."""
    gm, pm, wcg, wcp = design.margins(ct.tf(1, [1, 2, 1, 0]))
    w_c = np.roots([1, 0, 1, -1]).real[np.abs(np.roots([1, 0, 1, -1]).imag) < 1e-12][0]
    assert gm == pytest.approx(2.0, rel=1e-9) and wcg == pytest.approx(1.0, rel=1e-9)
    assert wcp == pytest.approx(w_c, rel=1e-6)
    assert pm == pytest.approx(90 - 2 * math.degrees(math.atan(w_c)), abs=1e-4)


def test_the_tuned_inner_loop_meets_its_design_constraints():
    gains = json.loads(TUNED_GAINS.read_text())["gains"]
    paper = design.analyse_inner_loop(design.PAPER_GAINS["Kp_phi"], design.PAPER_GAINS["Kd_phi"], PARAMS)
    tuned = design.analyse_inner_loop(gains["Kp_phi"], gains["Kd_phi"], PARAMS)
    assert min(tuned.pm) >= 44.5 and tuned.mimo_gain_margin >= 1.99 and tuned.shape_radius < 1
    assert tuned.tracking_error < 0.6 * paper.tracking_error


def test_the_tuned_set_meets_its_specs_in_the_cosimulation(ssp_path):
    system = read_system(ssp_path)
    assert "tuned" in system.parameter_set_names
    tuned = simulate(ssp_path, "tuned")
    paper = simulate(ssp_path, "closed_loop")
    m, p = closed_loop_metrics(tuned, 1.0, math.pi / 4, 6.0), closed_loop_metrics(paper, 1.0, math.pi / 4, 6.0)
    assert m["v_overshoot"] <= 10.0 and m["v_settling"] <= 5.0 and abs(m["v_error"]) <= 1.0
    assert m["xi_overshoot"] <= 10.0 and abs(m["xi_error"]) <= 0.02
    assert abs(p["v_error"]) > 5.0                 # the paper's gains leave an 8 % speed error
    assert m["tracking_rms"] < 0.5 * p["tracking_rms"]
