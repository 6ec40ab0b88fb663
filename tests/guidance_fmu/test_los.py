"""Line-of-sight guidance geometry (guidance_fmu/snake_guidance/los.py), case by case."""
from __future__ import annotations

import math

import numpy as np
import pytest

from guidance_fmu.snake_guidance.los import Circle, LineOfSight, PathError, Polyline


def los(points, closed=False, delta=4.0, **kw):
    return LineOfSight(Polyline(tuple(points), closed), delta, **kw)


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
