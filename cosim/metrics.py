"""Figures of merit of a run, computed from its time series.

A serpentine gait makes v and xi ripple at the gait frequency (v at twice it), so step-response
figures are computed on the **gait-cycle average**: the average over one gait cycle of the phase
Phi (dPhi/dt = omega), centred on each instant, y_bar(t) = (1/2pi) int y dPhi over
[Phi(t) - pi, Phi(t) + pi]. Averaging in phase rather than in time removes every harmonic of
the gait also while omega changes (the closed loop starts near 29 rad/s and settles near
1 rad/s, so no fixed time window fits).

Step-response conventions (stated in the report):
* final value y_f: mean of the averaged signal over the last ``tail`` seconds;
* overshoot: (max of the averaged signal - y_f) / (y_f - y_0) in per cent (0 if it never exceeds);
* settling time: the first time after which the averaged signal stays within +-``band`` (a
  fraction of |y_f - y_0|) of y_f.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

G = 9.81  # m/s^2, for the cost of transport
#: a signal: anything numpy.asarray takes (a column of a result, a list)
ArrayLike = Any


def mean_over(t: ArrayLike, y: ArrayLike, last: float | None = None, since: float | None = None) -> float:
    """Mean of y over the last ``last`` seconds of the record (the samples with t >= t_end -
    last, to a nanosecond of round-off), or over t >= ``since``; over all of it without either."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if last is not None:
        since = t[-1] - last - 1e-9
    return float(np.mean(y if since is None else y[t >= since]))


def rms_over(t: ArrayLike, y: ArrayLike, since: float | None = None) -> float:
    """Root mean square of y over t >= ``since`` (all of it without)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    sel = y if since is None else y[t >= since]
    return float(np.sqrt(np.mean(sel ** 2)))


def phase_average(t: ArrayLike, y: ArrayLike, omega: ArrayLike) -> np.ndarray:
    """Gait-cycle average of y: (1/2pi) int y dPhi over [Phi(t) - pi, Phi(t) + pi] with
    Phi = int omega dt (trapezoids). NaN where the window leaves the record. The phase must
    be non-decreasing (omega >= 0; a negative omega is clipped to 0 for the averaging)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    w = np.maximum(np.asarray(omega, float), 0.0)
    phase = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))))
    F = np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(phase))))
    lo, hi = phase - math.pi, phase + math.pi
    out = (np.interp(hi, phase, F) - np.interp(lo, phase, F)) / (2 * math.pi)
    out[(lo < phase[0]) | (hi > phase[-1])] = np.nan
    return out


def step_metrics(t: ArrayLike, y: ArrayLike, y0: float | None = None, band: float = 0.05,
                 tail: float = 5.0) -> tuple[float, float, float]:
    """(final value, overshoot [%], settling time [s]) of a step response y(t)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    valid = np.isfinite(y)
    t, y = t[valid], y[valid]
    y0 = y[0] if y0 is None else y0
    final = float(np.mean(y[t >= t[-1] - tail]))
    span = final - y0
    if span == 0:
        return final, 0.0, 0.0
    excess = (y - final) / span
    overshoot = max(0.0, float(np.max(excess))) * 100.0
    outside = np.flatnonzero(np.abs(y - final) > band * abs(span))
    settling = 0.0 if outside.size == 0 else float(t[min(outside[-1] + 1, len(t) - 1)])
    return final, overshoot, settling


def fit_circle(x: ArrayLike, y: ArrayLike) -> tuple[float, float, float, float]:
    """Algebraic (Kasa) least-squares circle: (centre x, centre y, radius, max |residual|)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    A = np.c_[2 * x, 2 * y, np.ones_like(x)]
    cx, cy, c = np.linalg.lstsq(A, x ** 2 + y ** 2, rcond=None)[0]
    R = math.sqrt(c + cx ** 2 + cy ** 2)
    return cx, cy, R, float(np.max(np.abs(np.hypot(x - cx, y - cy) - R)))


def cost_of_transport(t: ArrayLike, power: ArrayLike, w_x: ArrayLike, w_y: ArrayLike, mass: float,
                      t_from: float | None = None) -> tuple[float, float, float]:
    """Positive mechanical work of the motors per weight and distance travelled by the centre
    of mass: CoT = int max(P, 0) dt / (m g d), from ``t_from`` to the end. Negative work (the
    motors braking) is not recovered, so it is not subtracted. Returns (CoT, work, distance)."""
    t = np.asarray(t, float)
    sel = slice(None) if t_from is None else (t >= t_from)
    tt, p = t[sel], np.asarray(power, float)[sel]
    x, y = np.asarray(w_x, float)[sel], np.asarray(w_y, float)[sel]
    work = float(np.trapezoid(np.maximum(p, 0.0), tt))
    distance = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    return work / (mass * G * distance), work, distance


def plant_steps_per_second(t: ArrayLike, steps_taken: ArrayLike, steps_rejected: ArrayLike) -> tuple[float, float]:
    """The plant's internal steps taken and rejected per simulated second over a run (its
    cumulative counters steps_taken, steps_rejected against the time column)."""
    seconds = float(t[-1] - t[0])
    return float(steps_taken[-1]) / seconds, float(steps_rejected[-1]) / seconds


def tracking_error(phi_ref: ArrayLike, phi: ArrayLike) -> float:
    """RMS of phi* - phi over all joints and samples given (rad)."""
    e = np.asarray(phi_ref, float) - np.asarray(phi, float)
    return float(np.sqrt(np.mean(e ** 2)))
