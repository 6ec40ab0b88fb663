"""path_following.ssp: plant, LOS guidance and controller in closed loop (issue #13)."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.master import simulate


@pytest.fixture(scope="module")
def line(path_ssp):
    return simulate(path_ssp, "line")


def test_from_2_m_off_the_line_the_snake_gets_within_0_2_m_and_stays(line):
    """Start 2 m right of a line at 45 deg, heading 45 deg off it (look-ahead 5 m): |e| first
    falls below 0.2 m at t = 10.2 s, overshoots to 0.25 m, and stays below 0.2 m from
    t = 18.7 s on (measured; bounds 15 s and 25 s); the gait's ripple is then RMS 0.07 m."""
    t, e = line["time"], line["guidance.cross_track_error"]
    assert e[0] == pytest.approx(-2.0, abs=1e-9)
    assert t[np.argmax(np.abs(e) < 0.2)] < 15.0
    assert np.abs(e[t >= 25.0]).max() < 0.2
    assert np.sqrt(np.mean(e[t >= 50.0] ** 2)) < 0.1


def test_the_snake_goes_around_the_circle_within_a_bound(path_ssp):
    """Radius 10 m, look-ahead 5 m: after 40 s |e| stays below 1.5 m (measured 1.35 m: plain LOS
    on a circle keeps a steady offset, outside it, plus the heading loop's lag); it goes on
    round."""
    r = simulate(path_ssp, "circle")
    t, e = r["time"], r["guidance.cross_track_error"]
    assert np.abs(e[t >= 40.0]).max() < 1.5
    assert r["guidance.along_track"][-1] > 60.0           # about one lap in 80 s
    assert r["plant.xi"][-1] - r["plant.xi"][0] > 5.0     # turned more than 286 deg, unwrapped
    assert np.abs(np.diff(r["guidance.xi_ref"])).max() < 0.05   # no 2 pi jumps


def test_the_zigzag_switches_segments_in_order(path_ssp):
    r = simulate(path_ssp, "zigzag")
    seg = r["guidance.segment"]
    assert set(np.unique(seg)) <= {1.0, 2.0, 3.0, 4.0} and seg[-1] >= 3
    assert np.all(np.diff(seg) >= 0)
    assert np.all(np.diff(r["guidance.along_track"]) > -1e-9)


def test_the_paper_sets_ignore_the_new_set_point_inputs(ssp_path):
    """system.ssp does not connect the controller's xi_ref_in, v_ref_in; reference_source = 0
    keeps the parameters' set-points (the paper runs are bit-identical: test_regression)."""
    from cosim.system import read_system
    connectors = dict(read_system(ssp_path).components["controller"].connectors)
    assert "xi_ref_in" not in connectors and "v_ref_in" not in connectors


def test_integral_los_removes_the_circles_standing_offset(path_ssp):
    """Plain LOS holds the turn only with a standing heading error, a steady offset of about
    1.27 m outside the 10 m circle; the integral of ILOS (sigma = 0.5 m/s) takes that offset up:
    after 40 s the gait-averaged cross-track error is within 0.05 m of the path and the RMS
    (the gait's ripple) below 0.12 m (measured 0.005 m and 0.062 m)."""
    from cosim import metrics
    los = simulate(path_ssp, "circle")
    ilos = simulate(path_ssp, "circle", {"guidance.guidance_law": 1})
    for r, offset_bound in ((los, None), (ilos, 0.05)):
        t, e = r["time"], r["guidance.cross_track_error"]
        averaged = metrics.phase_average(t, e, r["controller.omega"])
        steady = (t >= 40.0) & np.isfinite(averaged)
        if offset_bound is None:
            assert averaged[steady].mean() < -1.0                 # outside, by more than a metre
        else:
            assert np.abs(averaged[steady]).max() < offset_bound
            assert metrics.rms_over(t, e, since=40.0) < 0.12
