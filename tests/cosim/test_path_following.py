"""path_following.ssp: plant, guidance and controller in closed loop.

The shipped sets run the best law (integral LOS with the controller's curvature feed-forward,
the zig-zag filleted); the ``*_los`` sets keep plain LOS. The targets are asserted from
``studies.path_following`` (the report's own figures of merit), each with its margin stated;
the same kind of targets hold on other geometries given as start values."""
from __future__ import annotations

import math

import numpy as np
import pytest

from controller_fmu.snake_controller.controller import ControllerSettings
from cosim.master import simulate
from experiments.paths import PATH_SETS
from studies import path_following as pf


@pytest.fixture(scope="module")
def measured(path_ssp):
    runs = pf.run_sets(path_ssp)
    return runs, pf.measure_sets(runs)


#: the one target not met, with the record of docs/evidence.json that states its figure: integral
#: LOS settles on the flat line later than plain LOS (what it integrates inside its 0.75 m band on
#: the approach adds to the overshoot)
UNMET = {("line", "stays"): "path.line.stays"}


def _case(target):
    record = UNMET.get((target.set, target.key))
    if record is None:
        return target
    return pytest.param(target, marks=pytest.mark.xfail(
        strict=True, reason=f"integral LOS settles on the flat line later than plain LOS "
                            f"(docs/evidence.json: {record} against path.line_los.stays)"))


@pytest.mark.parametrize("target", [_case(t) for t in pf.TARGETS], ids=lambda t: f"{t.set}-{t.key}")
def test_the_guidance_meets_its_target(measured, target):
    """Each figure of merit of studies.path_following.TARGETS within its bound (a number, or
    plain LOS's same figure). The unmet one asserts first what does hold: the record that states
    it is in the evidence catalogue, and the line is held for good within a second of plain
    LOS's time."""
    from studies.evidence.probes import catalogue
    _, m = measured
    record = UNMET.get((target.set, target.key))
    if record is not None:
        assert record in catalogue().specs()
        assert m["line"]["stays"] is not None and m["line"]["stays"] <= m["line_los"]["stays"] + 1.0
    assert target.met(m), (target, m[target.set][target.key], target.bound_value(m))


def test_plain_los_keeps_the_offsets_the_best_law_removes(measured):
    """What the sets compare: plain LOS holds the circle 1.26 m outside (a standing heading
    error), the slope's line 0.44 m downhill, and leaves 2-3 m at the zig-zag's sharp corners;
    the best law removes each to a twentieth or less."""
    _, m = measured
    assert m["circle_los"]["offset"] > 1.0 and m["circle"]["offset"] < m["circle_los"]["offset"] / 20
    assert m["line_slope_los"]["offset"] > 0.4 and m["line_slope"]["offset"] < m["line_slope_los"]["offset"] / 10
    assert m["zigzag_los"]["corner_max"] > 2.0 > 4 * m["zigzag"]["corner_max"]


def test_the_feed_forward_alone_removes_most_of_the_circles_offset(path_ssp):
    """Plain LOS with the feed-forward (no integral): the circle's offset falls from 1.26 m to
    0.032 m (measured), what the identified gamma(kappa) relation leaves to the heading loop."""
    r = simulate(path_ssp, "circle_los", start_values={"controller.curvature_feedforward": True})
    assert pf.steady_offset(r, 40.0) < 0.05
    assert np.all(r["controller.gamma_ff"][r["time"] > 1.0] == pytest.approx(
        -0.1 / ControllerSettings().curvature_per_gamma, rel=1e-12))


@pytest.mark.parametrize("name,values", [
    ("circle", {"guidance.circle_radius": 15.0, "guidance.circle_y": 15.0}),
    ("circle", {"guidance.circle_radius": 7.0, "guidance.circle_y": -7.0, "guidance.circle_direction": -1}),
])
def test_other_circles_meet_the_circles_targets(path_ssp, name, values):
    """Radius 15 m counter-clockwise and radius 7 m clockwise (through the start): RMS <= 0.12 m
    and gait-averaged offset <= 0.05 m from 40 s on, as on the shipped circle (measured 0.067 /
    0.004 m and 0.060 / 0.018 m)."""
    m = pf.measure(simulate(path_ssp, name, start_values=values), {**PATH_SETS[name], **values}, 40.0)
    assert m["rms"] < 0.12 and m["offset"] < 0.05


@pytest.mark.parametrize("offset_m,angle", [(3.0, 0.0), (-1.5, math.radians(-30.0))])
def test_other_lines_meet_the_lines_targets(path_ssp, offset_m, angle):
    """A line along x 3 m to the left and one at -30 deg 1.5 m to the right: the best law gets
    within 0.2 m as soon as plain LOS (10.42 s both; 9.39 s against 9.38 s: one communication
    step), with a gait-averaged offset <= 0.02 m after 50 s (0.003 m). Measured, not asserted:
    it stays within 0.2 m for good later than plain LOS (15.32 s against 15.08 s; 18.41 s
    against 9.38 s), the price of the integral on a flat line (docs/path-following.md)."""
    nx, ny = -math.sin(angle), math.cos(angle)
    ax, ay = -10 * math.cos(angle) + offset_m * nx, -10 * math.sin(angle) + offset_m * ny
    values = {"guidance.wp_x[1]": ax, "guidance.wp_y[1]": ay,
              "guidance.wp_x[2]": ax + 160 * math.cos(angle), "guidance.wp_y[2]": ay + 160 * math.sin(angle)}
    best, plain = (pf.measure(simulate(path_ssp, name, start_values=values), {**PATH_SETS[name], **values})
                   for name in ("line", "line_los"))
    assert best["first"] <= plain["first"] + 0.01 + 1e-9
    assert best["offset"] < 0.02


@pytest.mark.parametrize("values", [
    {"guidance.corner_radius": 12.0},
    {"guidance.wp_y[2]": 8.0, "guidance.wp_y[3]": -8.0, "guidance.wp_y[4]": 8.0, "guidance.wp_y[5]": -8.0},
])
def test_other_zigzags_stay_near_their_corners(path_ssp, values):
    """12 m fillets, and a flatter zig-zag (+-8 m): the largest error near a corner stays below
    0.6 m (measured 0.52 and 0.48 m), against 2-3 m at sharp corners with plain LOS."""
    m = pf.measure(simulate(path_ssp, "zigzag", start_values=values), {**PATH_SETS["zigzag"], **values})
    assert len(m["corners"]) == 3 and m["corner_max"] < 0.6


def test_a_steeper_slope_is_still_held_by_the_integral(path_ssp):
    """8 deg across the line: plain LOS keeps 0.79 m, beyond the 0.75 m band, but the snake's
    approach and its ripple pass inside the band, where the integral starts and then takes the
    offset away: the gait-averaged offset after 50 s is below 0.06 m
    (measured 0.052 m)."""
    values = {"plant.slope": math.radians(8.0)}
    r = simulate(path_ssp, "line_slope", start_values=values)
    assert pf.steady_offset(r, 50.0) < 0.06


def test_the_snake_goes_around_the_circle_without_jumps(path_ssp):
    r = simulate(path_ssp, "circle")
    assert r["guidance.along_track"][-1] > 60.0           # about one lap in 80 s
    assert r["plant.xi"][-1] - r["plant.xi"][0] > 5.0     # turned more than 286 deg, unwrapped
    assert np.abs(np.diff(r["guidance.xi_ref"])).max() < 0.05   # no 2 pi jumps
    assert set(np.unique(r["guidance.curvature"])) == {0.1}


def test_the_zigzag_switches_its_pieces_in_order(path_ssp):
    """Lines and fillets alternate (7 pieces); the curvature is 0 on the lines and +-1/10 m on
    the arcs, in the arcs' turning sense."""
    r = simulate(path_ssp, "zigzag")
    seg, kappa = r["guidance.segment"], r["guidance.curvature"]
    assert np.all(np.diff(seg) >= 0) and seg[-1] == 7
    assert np.all(np.diff(r["guidance.along_track"]) > -1e-9)
    on_arcs = seg % 2 == 0
    assert np.all(kappa[~on_arcs] == 0.0)
    assert set(np.unique(kappa[on_arcs])) == {-0.1, 0.1}
    assert np.all(np.sign(kappa[seg == 2]) == -1.0)        # 26.6 deg -> -45 deg: a right turn


def test_the_paper_sets_ignore_the_new_inputs(ssp_path):
    """system.ssp does not connect the controller's xi_ref_in, v_ref_in, curvature_in;
    reference_source = 0 keeps the parameters' set-points, kappa = 0 gives no feed-forward (the
    paper runs are bit-identical: test_regression)."""
    from cosim.system import read_system
    connectors = dict(read_system(ssp_path).components["controller"].connectors)
    assert not {"xi_ref_in", "v_ref_in", "curvature_in"} & set(connectors)
