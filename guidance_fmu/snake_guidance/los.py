"""Line-of-sight (LOS) path-following guidance: from the snake's centre of mass and heading to a
heading reference. Pure numpy, no FMI.

With the centre of mass p at signed cross-track distance e from the path (positive to the left
of the path's direction), the path's direction gamma_p at the closest point and the look-ahead
distance Delta, the LOS heading is (Liljebäck, Pettersen, Stavdahl and Gravdahl, *Snake Robots:
Modelling, Mechatronics, and Control*, Springer 2013, ch. 8, path following; for a path along x
this is theta_ref = -arctan(p_y / Delta)):

    chi = gamma_p - arctan(e / Delta)

Continuity. chi lies in (-pi, pi]; the snake's heading xi (the mean link angle) is continuous and
grows beyond +-pi while circling. The output is xi_ref = xi + wrap(chi - xi), the angle equal to
chi modulo 2 pi that lies within pi of the snake's own heading: no 2 pi jumps when gamma_p passes
+-pi, and the heading loop (which wraps xi* - xi itself) turns the short way. It can jump only
where chi - xi passes +-pi, i.e. with the snake pointing straight away from the LOS direction.

Paths: a polyline of waypoints, open or closed, with the active segment switched when the
projection of p passes the segment's end (``"projection"``) or p comes within an acceptance
radius of its end (``"acceptance"``); or a circle with centre, radius and direction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SWITCH_RULES = {0: "projection", 1: "acceptance"}
#: values of the parameter ``guidance_law``
GUIDANCE_LAWS = {0: "los", 1: "ilos"}
PATH_TYPES = {0: "polyline", 1: "circle"}


class PathError(ValueError):
    """A path or guidance setting is degenerate; the message names the variable."""


def wrap_angle(a):
    """Map an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class GuidanceOutput:
    xi_ref: float
    cross_track_error: float
    along_track: float
    segment: int            # 1-based active segment (1 on a circle)
    done: bool              # past the end of an open path


@dataclass(frozen=True)
class Polyline:
    points: tuple           # ((x, y), ...), at least two
    closed: bool = False

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float).reshape(-1, 2)
        if len(pts) < 2:
            raise PathError(f"wp_count={len(pts)} is invalid: a path needs at least 2 waypoints")
        if not np.isfinite(pts).all():
            raise PathError("waypoints must be finite")
        ends = list(range(len(pts))) if self.closed else list(range(len(pts) - 1))
        for k in ends:
            (ax, ay), (bx, by) = pts[k].tolist(), pts[(k + 1) % len(pts)].tolist()
            length = math.hypot(bx - ax, by - ay)      # Python floats: inf, not a numpy warning
            j = (k + 1) % len(pts)
            if length == 0.0:
                raise PathError(f"wp_x[{j + 1}], wp_y[{j + 1}] = ({bx!r}, {by!r}) equals waypoint "
                                f"{k + 1}: consecutive waypoints must differ")
            if not math.isfinite(length):
                raise PathError(f"waypoints {k + 1} ({ax!r}, {ay!r}) and {j + 1} ({bx!r}, {by!r}) "
                                f"are invalid: the segment between them is {length!r} m long")

    @property
    def segments(self) -> int:
        """The number of segments (one more for a closed path)."""
        n = len(self.points)
        return n if self.closed else n - 1

    def segment(self, k):
        """(start a, unit direction t, length L) of segment k (0-based, modulo for closed)."""
        pts = self.points
        a = np.asarray(pts[k % len(pts)], float)
        b = np.asarray(pts[(k + 1) % len(pts)], float)
        d = b - a
        L = float(np.hypot(*d))
        return a, d / L, L


@dataclass(frozen=True)
class Circle:
    centre: tuple
    radius: float
    direction: int = 1      # +1 counter-clockwise, -1 clockwise

    def __post_init__(self):
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise PathError(f"circle_radius={self.radius!r} is invalid: it must be > 0")
        if self.direction not in (-1, 1):
            raise PathError(f"circle_direction={self.direction!r} is invalid: it must be 1 "
                            "(counter-clockwise) or -1 (clockwise)")


class LineOfSight:
    """LOS guidance along a path. State: the active segment and the path covered (polyline:
    completed segments; circle: the angle travelled). :meth:`evaluate` is free of side
    effects (the FMU's outputs); :meth:`advance` commits the sample (the FMU's doStep)."""

    def __init__(self, path, lookahead: float, switch_rule: str = "projection",
                 acceptance_radius: float = 1.0, law: str = "los", sigma: float = 0.0,
                 integral_bound: float = math.inf):
        if law not in GUIDANCE_LAWS.values():
            raise PathError(f"guidance_law={law!r} is unknown; one of {', '.join(GUIDANCE_LAWS.values())}")
        if not (math.isfinite(sigma) and sigma >= 0):
            raise PathError(f"ilos_gain={sigma!r} is invalid: it must be finite and >= 0")
        if not integral_bound > 0:
            raise PathError(f"ilos_bound={integral_bound!r} is invalid: it must be > 0")
        self.law, self.sigma, self.integral_bound = law, float(sigma), float(integral_bound)
        if not (math.isfinite(lookahead) and lookahead > 0):
            raise PathError(f"lookahead={lookahead!r} is invalid: it must be > 0")
        if switch_rule not in SWITCH_RULES.values():
            raise PathError(f"switch_rule={switch_rule!r} is unknown")
        if switch_rule == "acceptance" and not acceptance_radius > 0:
            raise PathError(f"acceptance_radius={acceptance_radius!r} is invalid: it must be > 0")
        self.path, self.lookahead = path, float(lookahead)
        self.switch_rule, self.acceptance_radius = switch_rule, float(acceptance_radius)
        self.reset()

    def reset(self):
        """Back to the first segment with nothing covered."""
        self.completed = 0          # segment traversals completed (polyline)
        self.covered = 0.0          # their length
        self.angle = None           # last polar angle around a circle's centre
        self.y_int = 0.0            # the ILOS integral state
        self.travelled = 0.0        # arc length travelled around a circle

    # ------------------------------------------------------------------ polyline
    def _passed(self, k, p):
        a, t, L = self.path.segment(k)
        if self.switch_rule == "projection":
            return float(np.dot(p - a, t)) >= L
        return float(np.hypot(*(a + L * t - p))) <= self.acceptance_radius

    def _active(self, p):
        """(segments completed, length covered) after switching at p (not committed)."""
        completed, covered = self.completed, self.covered
        last = None if self.path.closed else self.path.segments - 1
        for _ in range(self.path.segments):          # at most one lap per sample
            k = completed if last is None else min(completed, last)
            if (last is not None and k == last) or not self._passed(k, p):
                break
            covered += self.path.segment(k)[2]
            completed += 1
        return completed, covered

    def _polyline(self, p, xi) -> GuidanceOutput:
        completed, covered = self._active(p)
        last = self.path.segments - 1
        k = completed if self.path.closed else min(completed, last)
        a, t, L = self.path.segment(k)
        r = p - a
        s = float(np.dot(r, t))
        e = float(t[0] * r[1] - t[1] * r[0])
        done = (not self.path.closed) and k == last and s >= L
        along = covered + min(max(s, 0.0), L)
        chi = math.atan2(t[1], t[0]) - self._steer(e)
        return GuidanceOutput(xi + wrap_angle(chi - xi), e, along,
                              (k % self.path.segments) + 1, done)

    # ------------------------------------------------------------------ circle
    def _circle(self, p, xi) -> GuidanceOutput:
        c = self.path
        r = p - np.asarray(c.centre, float)
        rho = float(np.hypot(*r))
        phi = math.atan2(r[1], r[0]) if rho > 0 else 0.0
        e = c.direction * (c.radius - rho)
        step = 0.0 if self.angle is None else wrap_angle(phi - self.angle)
        along = self.travelled + c.direction * c.radius * step
        chi = phi + c.direction * math.pi / 2 - self._steer(e)
        return GuidanceOutput(xi + wrap_angle(chi - xi), e, along, 1, False)

    # ------------------------------------------------------------------ the law
    def _steer(self, e) -> float:
        """The steering angle away from the path direction: arctan(e / Delta) (LOS), or
        arctan((e + sigma y_int) / Delta) (integral LOS: Borhaug, Pavlov and Pettersen, CDC
        2008; Kelasidi et al., IEEE T-RO 2017, for snake robots)."""
        if self.law == "ilos":
            return math.atan((e + self.sigma * self.y_int) / self.lookahead)
        return math.atan(e / self.lookahead)

    def _integrate(self, e, h):
        """ILOS: y_int' = Delta e / ((e + sigma y_int)^2 + Delta^2), forward Euler over h, with
        |sigma y_int| held within the bound (anti-wind-up)."""
        d = self.lookahead
        self.y_int += h * d * e / ((e + self.sigma * self.y_int) ** 2 + d * d)
        if self.sigma > 0:
            limit = self.integral_bound / self.sigma
            self.y_int = min(max(self.y_int, -limit), limit)

    # ------------------------------------------------------------------ interface
    def evaluate(self, x, y, xi) -> GuidanceOutput:
        """The LOS output at the position (x, y) and heading xi, without committing it."""
        p = np.array([x, y], dtype=float)
        return self._circle(p, xi) if isinstance(self.path, Circle) else self._polyline(p, xi)

    def advance(self, x, y, xi, h=0.0):
        """Commit the sample at (x, y): the switched segment, or the angle travelled; with ILOS
        the integral over the step ``h``, reset when the active segment changes (the new
        segment's cross-track error starts afresh: the old integral held the offset of another
        direction, and carrying it over would kick the snake off the new segment)."""
        p = np.array([x, y], dtype=float)
        if self.law == "ilos":
            self._integrate(self.evaluate(x, y, xi).cross_track_error, h)
        if isinstance(self.path, Circle):
            self.travelled = self._circle(p, xi).along_track
            r = p - np.asarray(self.path.centre, float)
            self.angle = math.atan2(r[1], r[0]) if np.hypot(*r) > 0 else 0.0
        else:
            completed = self.completed
            self.completed, self.covered = self._active(p)
            if self.completed != completed:
                self.y_int = 0.0

    def get_state(self) -> dict:
        """The active segment and the path covered, for the FMU state."""
        return {"completed": self.completed, "covered": self.covered, "angle": self.angle,
                "travelled": self.travelled, "y_int": self.y_int}

    def set_state(self, state: dict):
        """Restore a state made by ``get_state``."""
        self.completed, self.covered = int(state["completed"]), float(state["covered"])
        self.angle = None if state["angle"] is None else float(state["angle"])
        self.travelled = float(state["travelled"])
        self.y_int = float(state.get("y_int", 0.0))
