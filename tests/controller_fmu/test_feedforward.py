"""The curvature feed-forward gamma_ff = -kappa / c (heading.py curvature_feedforward):
its constant c re-identified from the plant, the relation's linearity in gamma and its
independence of the speed, as the averaged model predicts; the output clamp gamma_max and the
log's warning where a path turns tighter than gamma_max allows."""
from __future__ import annotations

import math

import numpy as np
import pytest

from controller_fmu.snake_controller.controller import (
    TURNING_RADIUS_AT_10_DEG,
    ControllerSettings,
    HierarchicalController,
)
from controller_fmu.snake_controller.heading import curvature_feedforward, unreachable_curvature
from cosim import metrics
from cosim.master import simulate


def turning_curvature(ssp, gamma, omega0=3.0):
    """The curvature 1/R of the open-loop gait's circle at offset gamma (centre of mass after
    5 s, a least-squares circle)."""
    r = simulate(ssp, "turning_gait", start_values={"controller.gamma0": gamma, "controller.omega0": omega0},
                 stop_time=40.0)
    sel = r["time"] >= 5.0
    _, _, radius, residual = metrics.fit_circle(r["plant.w_x"][sel], r["plant.w_y"][sel])
    assert residual < 0.05 * radius                  # a circle (the body ripple: 2.5 % at 20 deg)
    return 1.0 / radius, float(np.mean(r["plant.v"][sel]))


def test_the_identified_constant_is_the_turning_gaits(ssp_path):
    """The default c = 1 / (12.16 m x 10 deg) is the paper's turning gait's circle, re-measured
    here to 0.5 %."""
    kappa, _ = turning_curvature(ssp_path, math.radians(10.0))
    assert 1.0 / kappa == pytest.approx(TURNING_RADIUS_AT_10_DEG, rel=5e-3)
    assert ControllerSettings().curvature_per_gamma == pytest.approx(kappa / math.radians(10.0), rel=5e-3)


def test_curvature_is_linear_in_gamma_and_does_not_depend_on_the_speed(ssp_path):
    """kappa / gamma is nearly one constant: at gamma = 5 deg within 3 % of the 10 deg value; at
    20 deg the turn is 10 % tighter than linear (measured 0.461 and 0.519 per m and rad against
    0.471: the feed-forward errs on the safe side, a wider turn, and the heading loop takes up
    the rest). Between gait frequencies 2 and 4 rad/s the speed v grows by half (2.05 to 3.12 m/s)
    and the curvature changes by 6 % (0.0855 to 0.0806 per m): as the averaged model predicts
    (theta' = (lambda_2 / lambda_1) v gamma, a curvature without v), to first order; gamma_ff
    is therefore a function of kappa alone."""
    c = ControllerSettings().curvature_per_gamma
    small, large = (turning_curvature(ssp_path, math.radians(g))[0] / math.radians(g) for g in (5.0, 20.0))
    assert small == pytest.approx(c, rel=0.03)
    assert c < large < 1.12 * c
    slow, fast = (turning_curvature(ssp_path, math.radians(10.0), omega0=w) for w in (2.0, 4.0))
    assert fast[1] > 1.4 * slow[1]
    assert slow[0] == pytest.approx(fast[0], rel=0.08)


def test_the_feed_forward_holds_the_sign_convention_and_the_switch():
    """kappa > 0 (a path turning left, xi growing) needs gamma < 0 (heading.py HEADING_SIGN);
    off, or on a straight path, it is exactly 0 (not -0.0)."""
    s = ControllerSettings()
    assert curvature_feedforward(0.1, s) == pytest.approx(-0.1 / s.curvature_per_gamma, rel=1e-15)
    assert curvature_feedforward(0.1, s) < 0
    assert math.copysign(1.0, curvature_feedforward(0.0, s)) == 1.0
    s.curvature_feedforward = False
    assert curvature_feedforward(0.1, s) == 0.0


def test_gamma_is_held_within_gamma_max_and_an_unreachable_curvature_is_named():
    s = ControllerSettings(gamma_max=0.3)
    ctrl = HierarchicalController(5, s)
    _, _, _, gamma, errors = ctrl.evaluate(np.zeros(5), np.zeros(5), 0.0, 1.0, kappa=1.0)
    assert gamma == -0.3 and errors[4] == pytest.approx(-1.0 / s.curvature_per_gamma)
    reach = s.curvature_per_gamma * s.gamma_max
    assert unreachable_curvature(0.99 * reach, s) is None
    message = unreachable_curvature(0.5, s)
    assert "curvature_in = 0.5 1/m (a turn of radius 2 m)" in message
    assert f"smallest turning radius is {1.0 / reach:.3g} m" in message


def test_both_flavours_clamp_gamma_and_warn_once_of_an_unreachable_curvature(flavoured):
    """curvature_in = 1 /m (a 1 m turn) beyond gamma_max = pi/3's reach (2.03 m): gamma is -pi/3,
    gamma_ff the unclamped feed-forward, and the log warns once, naming both radii."""
    from tests.helpers import fmu_instance, get
    flavour, build = flavoured
    with fmu_instance(build["controller"], parameters={"curvature_in": 1.0, "xi_ref": 0.0}) as inst:
        for k in range(3):
            inst.fmu.doStep(0.01 * k, 0.01)
        gamma, gamma_ff = get(inst, "gamma", "gamma_ff")
        s = ControllerSettings()
        assert gamma == -math.pi / 3
        assert gamma_ff == pytest.approx(-1.0 / s.curvature_per_gamma, rel=1e-15)
        warnings = [text for status, text in inst.messages if status == 1 and "curvature_in" in text]
        assert len(warnings) == 1, inst.messages
        assert "a turn of radius 1 m" in warnings[0] and "smallest turning radius is 2.03 m" in warnings[0]
