"""Figures of merit on synthetic signals whose answers are known in closed form."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import metrics


def test_overshoot_and_settling_of_a_piecewise_linear_step():
    """0 -> 1.3 at t = 1 s, down to 1.0 at t = 3 s, then flat: overshoot 30 % exactly; the
    5 % band (|y - 1| <= 0.05) is entered for good where 1.3 - 0.15 (t - 1) = 1.05, t = 8/3 s."""
    t = np.round(np.arange(0, 10.0 + 1e-9, 1e-3), 12)
    y = np.interp(t, [0, 1, 3, 10], [0, 1.3, 1.0, 1.0])
    final, overshoot, settling = metrics.step_metrics(t, y, y0=0.0)
    assert final == pytest.approx(1.0, abs=1e-12)
    assert overshoot == pytest.approx(30.0, abs=1e-9)
    assert settling == pytest.approx(8 / 3, abs=1e-3)          # the sampling grid


def test_overshoot_of_a_second_order_step():
    zeta, wn = 0.3, 2.0
    t = np.arange(0, 30, 1e-4)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    _, overshoot, _ = metrics.step_metrics(t, y, y0=0.0)
    assert overshoot == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), abs=1e-5)


def test_no_overshoot_and_a_step_down():
    t = np.linspace(0, 40, 4001)
    y = 2.0 * np.exp(-t)                       # from 2 down to 0 (monotonic: no overshoot)
    final, overshoot, settling = metrics.step_metrics(t, y, y0=2.0, tail=1.0)
    assert overshoot < 1e-9
    # within 5 % of the step (2 - final) of the final value: 2 e^-t - final <= 0.05 (2 - final)
    expected = -math.log((final + 0.05 * (2 - final)) / 2)
    assert settling == pytest.approx(expected, abs=0.011)


def test_phase_average_removes_gait_harmonics_while_omega_changes():
    """y = c + A sin(Phi) + B sin(2 Phi) with a chirp omega(t) = 1 + 2t: the phase average is c
    up to the trapezoid error O(dPhi^2)."""
    t = np.linspace(0, 10, 20001)
    omega = 1 + 2 * t
    phase = t + t ** 2
    y = 0.7 + 0.3 * np.sin(phase + 0.4) + 0.1 * np.sin(2 * phase)
    avg = metrics.phase_average(t, y, omega)
    ok = np.isfinite(avg)
    assert ok.sum() > 0.8 * len(t)
    np.testing.assert_allclose(avg[ok], 0.7, atol=2e-5)


def test_circle_fit_and_residual():
    s = np.linspace(0, 5, 400)
    cx, cy, R, resid = metrics.fit_circle(3 + 7 * np.cos(s), -2 + 7 * np.sin(s))
    assert (cx, cy, R) == pytest.approx((3, -2, 7), abs=1e-10) and resid < 1e-10


def test_cost_of_transport_counts_positive_work_only():
    """Power alternating +P / -P/2 each half second while moving 0.5 m/s for 10 s on a line:
    positive work = P * 5 s, distance 5 m, CoT = 5P / (m g 5)."""
    t = np.arange(0, 10.0001, 0.001)
    power = np.where(np.floor(2 * t) % 2 == 0, 4.0, -2.0)
    cot, work, distance = metrics.cost_of_transport(t, power, 0.5 * t, 0 * t, mass=6.0)
    assert distance == pytest.approx(5.0, rel=1e-9)
    assert work == pytest.approx(4.0 * 5.0, rel=2e-3)        # the switching trapezoids
    assert cot == pytest.approx(work / (6.0 * metrics.G * 5.0), rel=1e-12)


def test_tracking_error_of_a_sinusoid():
    t = np.linspace(0, 2 * math.pi, 100001)
    assert metrics.tracking_error(0.2 * np.sin(t), 0 * t) == pytest.approx(0.2 / math.sqrt(2), rel=1e-4)
