"""Line-of-sight guidance geometry (guidance_fmu/snake_guidance/los.py), case by case."""
from __future__ import annotations

import math

import numpy as np
import pytest

from guidance_fmu.snake_guidance.los import Circle, LineOfSight, PathError, Polyline


def los(points, closed=False, delta=4.0, corner_radius=0.0, **kw):
    return LineOfSight(Polyline(tuple(points), closed, corner_radius), delta, **kw)


def test_projection_and_the_sign_of_the_cross_track_error():
    g = los([(0, 0), (10, 0)])
    left, right = g.evaluate(3.0, 2.0, 0.0), g.evaluate(3.0, -2.0, 0.0)
    assert left.cross_track_error == 2.0 and right.cross_track_error == -2.0
    assert left.along_track == right.along_track == 3.0
    assert left.xi_ref == pytest.approx(-math.atan(2.0 / 4.0), rel=1e-15)   # chi = -arctan(e / Delta)
    assert right.xi_ref == pytest.approx(math.atan(2.0 / 4.0), rel=1e-15)
    diagonal = los([(0, 0), (1, 1)]).evaluate(0.0, 1.0, 0.0)                 # left of a 45 deg path
    assert diagonal.cross_track_error == pytest.approx(math.sqrt(0.5), rel=1e-15)
    assert diagonal.along_track == pytest.approx(math.sqrt(0.5), rel=1e-15)


def test_switching_by_projection_and_by_acceptance_radius():
    points = [(0, 0), (10, 0), (10, 10)]
    g = los(points)
    assert g.evaluate(9.9, 1.0, 0.0).segment == 1
    beyond = g.evaluate(10.5, 3.0, 0.0)             # projection past the end of segment 1
    assert beyond.segment == 2 and beyond.cross_track_error == pytest.approx(-0.5)   # right of +y
    assert beyond.along_track == pytest.approx(10.0 + 3.0)
    assert g.completed == 0                          # evaluate commits nothing
    g.advance(10.5, 3.0, 0.0)
    assert g.completed == 1 and g.evaluate(9.0, 3.0, 0.0).segment == 2
    r = los(points, switch_rule="acceptance", acceptance_radius=1.0)
    assert r.evaluate(10.5, 3.0, 0.0).segment == 1   # past the end but 3 m from the waypoint
    assert r.evaluate(9.5, 0.5, 0.0).segment == 2    # within 1 m of it


def test_an_open_path_is_done_past_its_end_and_a_closed_one_wraps():
    g = los([(0, 0), (10, 0), (10, 10)])
    g.advance(11.0, 1.0, 0.0)
    end = g.evaluate(10.0, 12.0, math.pi / 2)
    assert end.done and end.segment == 2
    assert not g.evaluate(10.0, 5.0, math.pi / 2).done
    square = los([(0, 0), (10, 0), (10, 10), (0, 10)], closed=True)
    for x, y in ((10.5, 0.5), (10.5, 10.5), (-0.5, 10.5), (-0.5, -0.5)):
        square.advance(x, y, 0.0)
    again = square.evaluate(5.0, 0.0, 0.0)
    assert again.segment == 1 and not again.done
    assert again.along_track == pytest.approx(40.0 + 5.0)      # one lap and a half segment


def test_xi_ref_is_continuous_when_the_path_direction_passes_pi():
    """Two segments at +170 and -170 deg: the path direction jumps from 2.97 to -2.97 rad at the
    corner, xi_ref (next to the snake's own xi, which is continuous) only turns by 20 deg."""
    a = math.radians(170.0)
    corner = (10 * math.cos(a), 10 * math.sin(a))
    end = (corner[0] + 10 * math.cos(-a), corner[1] + 10 * math.sin(-a))
    g = los([(0, 0), corner, end], delta=2.0)
    xi, refs = a, []
    for s in np.linspace(0, 20, 401):
        x, y = (s * math.cos(a), s * math.sin(a)) if s <= 10 else (
            corner[0] + (s - 10) * math.cos(-a), corner[1] + (s - 10) * math.sin(-a))
        xi = a if s <= 10 else a + math.radians(20.0)          # the snake turns, unwrapped
        out = g.evaluate(x, y, xi)
        g.advance(x, y, xi)
        refs.append(out.xi_ref)
    jumps = np.abs(np.diff(refs))
    assert jumps.max() < math.radians(25.0)
    assert refs[-1] == pytest.approx(a + math.radians(20.0), abs=1e-9)   # 190 deg, not -170


def test_circle_tangent_and_the_sign_of_e_inside_and_outside():
    ccw = LineOfSight(Circle((0.0, 10.0), 10.0, 1), 5.0)
    on = ccw.evaluate(0.0, 0.0, 0.0)
    assert on.cross_track_error == 0.0 and on.xi_ref == pytest.approx(0.0, abs=1e-15)  # +x
    inside, outside = ccw.evaluate(0.0, 1.0, 0.0), ccw.evaluate(0.0, -1.0, 0.0)
    assert inside.cross_track_error == pytest.approx(1.0) and outside.cross_track_error == pytest.approx(-1.0)
    assert inside.xi_ref == pytest.approx(-math.atan(1 / 5))            # steer out, right
    cw = LineOfSight(Circle((0.0, 10.0), 10.0, -1), 5.0)
    assert cw.evaluate(0.0, 0.0, math.pi).xi_ref == pytest.approx(math.pi)   # -x
    assert cw.evaluate(0.0, 1.0, math.pi).cross_track_error == pytest.approx(-1.0)


def test_circling_keeps_xi_ref_next_to_the_growing_heading():
    """Three laps counter-clockwise on the circle: xi grows to 6 pi, xi_ref follows it (no
    2 pi jumps), and the path covered is 3 circumferences."""
    g = LineOfSight(Circle((0.0, 10.0), 10.0, 1), 5.0)
    for phi in np.linspace(-math.pi / 2, -math.pi / 2 + 6 * math.pi, 1201):
        xi = phi + math.pi / 2
        x, y = 10 * math.cos(phi), 10 + 10 * math.sin(phi)
        out = g.evaluate(x, y, xi)
        assert abs(out.xi_ref - xi) < 1e-9
        g.advance(x, y, xi)
    assert out.along_track == pytest.approx(3 * 2 * math.pi * 10.0, rel=1e-9)


@pytest.mark.parametrize("make,message", [
    (lambda: Polyline(((0, 0), (0, 0), (1, 1))), r"wp_x\[2\], wp_y\[2\] = \(0.0, 0.0\) equals waypoint 1"),
    (lambda: Polyline(((1, 1),)), r"wp_count=1 is invalid"),
    (lambda: Polyline(((0, 0), (1, 0), (0, 0)), closed=True), r"wp_x\[1\], wp_y\[1\] .* equals waypoint 3"),
    (lambda: LineOfSight(Polyline(((0, 0), (1, 0))), 0.0), r"lookahead=0.0 is invalid"),
    (lambda: Circle((0, 0), 0.0), r"circle_radius=0.0 is invalid"),
    (lambda: Circle((0, 0), 1.0, 0), r"circle_direction=0 is invalid"),
])
def test_degenerate_paths_are_refused_naming_the_variable(make, message):
    with pytest.raises(PathError, match=message):
        make()


def test_integral_los_integrates_the_error_and_is_bounded():
    """ILOS (Borhaug et al. 2008): xi_ref = gamma_p - arctan((e + sigma y) / Delta), y' = Delta e /
    ((e + sigma y)^2 + Delta^2) by forward Euler over the step; |sigma y| held at the bound."""
    g = los([(0, 0), (100, 0)], law="ilos", sigma=0.5, integral_bound=2.0)
    plain = los([(0, 0), (100, 0)])
    assert g.evaluate(3.0, 2.0, 0.0).xi_ref == plain.evaluate(3.0, 2.0, 0.0).xi_ref   # y = 0
    g.advance(3.0, 2.0, 0.0, 0.01)
    assert g.y_int == 0.01 * 4.0 * 2.0 / (2.0 ** 2 + 4.0 ** 2)
    assert g.evaluate(3.0, 2.0, 0.0).xi_ref == pytest.approx(-math.atan((2.0 + 0.5 * g.y_int) / 4.0),
                                                             rel=1e-15)
    for _ in range(20000):
        g.advance(3.0, 2.0, 0.0, 0.1)
    assert 0.5 * g.y_int == pytest.approx(2.0, rel=1e-12)          # anti-wind-up
    state = g.get_state()
    copy = los([(0, 0), (100, 0)], law="ilos", sigma=0.5, integral_bound=2.0)
    copy.set_state(state)
    assert copy.y_int == g.y_int and copy.evaluate(5.0, 1.0, 0.0) == g.evaluate(5.0, 1.0, 0.0)


def test_integral_los_starts_afresh_on_a_new_segment():
    g = los([(0, 0), (10, 0), (10, 10)], law="ilos", sigma=0.5)
    g.advance(5.0, 1.0, 0.0, 1.0)
    assert g.y_int > 0
    g.advance(10.5, 1.0, 0.0, 1.0)                 # past the first segment's end: switched
    assert g.completed == 1 and g.y_int == 0.0


@pytest.mark.parametrize("kw,message", [
    ({"law": "pid"}, "guidance_law='pid' is unknown"),
    ({"law": "ilos", "sigma": -1.0}, "ilos_gain=-1.0 is invalid"),
    ({"law": "ilos", "integral_bound": 0.0}, "ilos_bound=0.0 is invalid"),
])
def test_integral_los_settings_are_checked(kw, message):
    with pytest.raises(PathError, match=message):
        los([(0, 0), (1, 0)], **kw)


# ---------------------------------------------------------------------- fillets
ZIGZAG = ((0, 0), (20, 10), (40, -10), (60, 10), (80, -10))


def test_fillets_join_the_segments_with_tangent_arcs_of_the_corner_radius():
    """Corners replaced by arcs of R = 10 m: lines and arcs alternate, each piece ends where the
    next starts with the same direction (continuous tangent), each arc turns by its corner's
    angle dchi and starts R tan(|dchi| / 2) before its waypoint; the path is shorter than the
    polyline by sum(2 R tan(|dchi| / 2) - R |dchi|)."""
    R = 10.0
    path = Polyline(ZIGZAG, corner_radius=R)
    kinds = [p.curvature != 0.0 for p in path.pieces]
    assert kinds == [False, True] * 3 + [False]
    for a, b in zip(path.pieces[:-1], path.pieces[1:]):
        assert np.allclose(a.end, b.start, rtol=0, atol=1e-12)
        assert a.heading + a.curvature * a.length == pytest.approx(b.heading, abs=1e-12)
    headings = [math.atan2(by - ay, bx - ax) for (ax, ay), (bx, by) in zip(ZIGZAG[:-1], ZIGZAG[1:])]
    turns = [b - a for a, b in zip(headings[:-1], headings[1:])]
    arcs = path.pieces[1::2]
    for arc, turn, (wx, wy) in zip(arcs, turns, ZIGZAG[1:-1]):
        assert arc.curvature == math.copysign(1.0 / R, turn)
        assert arc.length == pytest.approx(R * abs(turn), rel=1e-15)
        assert math.dist(arc.start, (wx, wy)) == pytest.approx(R * math.tan(abs(turn) / 2), rel=1e-12)
    polyline = sum(math.dist(a, b) for a, b in zip(ZIGZAG[:-1], ZIGZAG[1:]))
    shorter = sum(2 * R * math.tan(abs(t) / 2) - R * abs(t) for t in turns)
    assert sum(p.length for p in path.pieces) == pytest.approx(polyline - shorter, rel=1e-14)
    assert Polyline(ZIGZAG).pieces == tuple(Polyline(ZIGZAG, corner_radius=0.0).pieces)
    assert len(Polyline(ZIGZAG).pieces) == 4 and all(p.curvature == 0.0 for p in Polyline(ZIGZAG).pieces)


def test_projection_onto_an_arc_is_radial():
    """A left turn of 90 deg at (10, 0) with R = 4: the arc's centre is (6, 4); a point at
    distance rho from it, 30 deg into the arc, has e = R - rho (left of the direction, inside
    the turn), along = line + R pi/6, path direction pi/6 and curvature 1/R."""
    g = los([(0, 0), (10, 0), (10, 10)], delta=4.0, corner_radius=4.0)
    first_line = 10.0 - 4.0
    a = math.radians(30.0)
    for rho in (3.0, 4.0, 5.5):
        x, y = 6.0 + rho * math.sin(a), 4.0 - rho * math.cos(a)
        out = g.evaluate(x, y, 0.0)
        assert out.segment == 2 and out.curvature == 0.25
        assert out.cross_track_error == pytest.approx(4.0 - rho, abs=1e-14)
        assert out.along_track == pytest.approx(first_line + 4.0 * a, rel=1e-14)
        assert out.xi_ref == pytest.approx(a - math.atan((4.0 - rho) / 4.0), abs=1e-14)
    assert g.evaluate(3.0, 0.5, 0.0).curvature == 0.0
    right = los([(0, 0), (10, 0), (10, -10)], corner_radius=4.0).evaluate(6.0 + 2.0, -4.0 + 2.0 * math.sqrt(3), 0.0)
    assert right.curvature == -0.25 and right.cross_track_error == pytest.approx(0.0, abs=1e-14)


def test_a_closed_filleted_path_laps_its_own_length():
    square = los([(0, 0), (10, 0), (10, 10), (0, 10)], closed=True, corner_radius=2.0)
    perimeter = 4 * (10.0 - 4.0) + 4 * (2.0 * math.pi / 2)
    assert sum(p.length for p in square.path.pieces) == pytest.approx(perimeter, rel=1e-14)
    for x, y in ((9.0, -0.5), (10.5, 1.0), (10.5, 9.0), (9.0, 10.5), (1.0, 10.5), (-0.5, 9.0),
                 (-0.5, 1.0), (1.0, -0.5), (5.0, -0.1)):
        square.advance(x, y, 0.0)
    again = square.evaluate(5.0, 0.0, 0.0)
    assert again.segment == 1 and again.along_track == pytest.approx(perimeter + 3.0, rel=1e-12)


def test_the_ilos_integral_carries_over_fillets_and_restarts_at_sharp_corners():
    """Where the path's direction is continuous (a fillet's ends) the integral keeps what it
    holds; at a sharp corner it restarts."""
    smooth = los([(0, 0), (10, 0), (10, 10)], law="ilos", sigma=0.5, corner_radius=4.0)
    smooth.advance(3.0, 0.5, 0.0, 1.0)
    held = smooth.y_int
    smooth.advance(6.5, 0.5, 0.0, 0.0)            # onto the arc, h = 0: nothing integrated
    assert smooth.completed == 1 and smooth.y_int == held != 0.0
    sharp = los([(0, 0), (10, 0), (10, 10)], law="ilos", sigma=0.5)
    sharp.advance(3.0, 0.5, 0.0, 1.0)
    sharp.advance(10.5, 0.5, 0.0, 0.0)
    assert sharp.completed == 1 and sharp.y_int == 0.0


def test_the_ilos_integral_runs_only_within_its_band():
    g = los([(0, 0), (100, 0)], law="ilos", sigma=0.5, integral_band=0.75)
    g.advance(5.0, 0.8, 0.0, 1.0)
    assert g.y_int == 0.0                       # |e| = 0.8 >= 0.75: held
    g.advance(5.0, 0.7, 0.0, 1.0)
    assert g.y_int == 4.0 * 0.7 / (0.7 ** 2 + 4.0 ** 2)


def test_a_circle_gives_its_signed_curvature():
    assert LineOfSight(Circle((0, 0), 5.0, 1), 2.0).evaluate(5.0, 0.0, 0.0).curvature == 0.2
    assert LineOfSight(Circle((0, 0), 5.0, -1), 2.0).evaluate(5.0, 0.0, 0.0).curvature == -0.2


@pytest.mark.parametrize("make,message", [
    (lambda: Polyline(((0, 0), (1, 0)), closed=True), r"wp_count=2 is invalid: a closed path needs at least 3"),
    (lambda: Polyline(ZIGZAG, corner_radius=-1.0), r"corner_radius=-1.0 is invalid: it must be finite and >= 0"),
    (lambda: Polyline(ZIGZAG, corner_radius=float("nan")), r"corner_radius=nan is invalid"),
    (lambda: Polyline(ZIGZAG, corner_radius=15.0),
     r"corner_radius=15.0 is too large: the segment from waypoint 3 to 4 is 28.2843 m long, its "
     r"fillets need 15 m at waypoint 3 and 15 m at waypoint 4"),
    (lambda: Polyline(((0, 0), (10, 0), (5, 0)), corner_radius=1.0),
     r"corner_radius=1.0 is impossible at waypoint 2: the path turns back on itself"),
    (lambda: LineOfSight(Polyline(((0, 0), (1, 0))), 1.0, law="ilos", integral_band=0.0), r"ilos_band=0.0 is invalid"),
])
def test_bad_fillets_are_refused_naming_the_variable(make, message):
    with pytest.raises(PathError, match=message):
        make()
