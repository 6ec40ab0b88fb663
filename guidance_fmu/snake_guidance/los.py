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

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .messages import say

SWITCH_RULES = {0: "projection", 1: "acceptance"}
#: values of the parameter ``guidance_law``
GUIDANCE_LAWS = {0: "los", 1: "ilos"}
PATH_TYPES = {0: "polyline", 1: "circle"}


class PathError(ValueError):
    """A path or guidance setting is degenerate; the message names the variable."""


def hypot(x, y) -> float:
    """C's hypot (numpy calls libm's), as kernel.c: Python's math.hypot is its own algorithm and
    differs from it in the last bits."""
    return float(np.hypot(x, y))


def wrap_angle(a):
    """Map an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class GuidanceOutput:
    xi_ref: float
    cross_track_error: float
    along_track: float
    segment: int            # 1-based active piece (1 on a circle)
    done: bool              # past the end of an open path
    curvature: float = 0.0  # signed curvature of the path at the projection [1/m], > 0 left


@dataclass(frozen=True)
class Piece:
    """A straight piece (curvature 0) or a circular arc of a path: start point, path direction
    there, length and signed curvature (> 0: turning left); for an arc also its centre, radius
    and the polar angle of the start around the centre. ``end``: the end point; ``sharp``: the
    path direction jumps where the piece starts (a corner without a fillet). The derived
    geometry is computed once per piece (as kernel.c's make_piece), not at every projection."""

    start: tuple
    heading: float
    length: float
    curvature: float = 0.0
    sharp: bool = False

    @functools.cached_property
    def tangent(self):
        """The unit direction at the start, (cos, sin) of the heading."""
        return math.cos(self.heading), math.sin(self.heading)

    @functools.cached_property
    def centre(self):
        """An arc's centre: 1/curvature to the left of its start (right where negative)."""
        (ax, ay), (tx, ty) = self.start, self.tangent
        return ax - ty / self.curvature, ay + tx / self.curvature

    @functools.cached_property
    def start_angle(self):
        """An arc's start as the polar angle around its centre."""
        (ax, ay), (cx, cy) = self.start, self.centre
        return math.atan2(ay - cy, ax - cx)

    @functools.cached_property
    def end(self):
        """The end point: length along the tangent, or around the arc."""
        (ax, ay), (tx, ty) = self.start, self.tangent
        if self.curvature == 0.0:
            return ax + self.length * tx, ay + self.length * ty
        (cx, cy), radius = self.centre, 1.0 / abs(self.curvature)
        a = self.start_angle + math.copysign(self.length / radius, self.curvature)
        return cx + radius * math.cos(a), cy + radius * math.sin(a)

    def project(self, x, y):
        """(s, e, direction): the arc length from the start to the projection of (x, y)
        (unclamped), the signed cross-track error (> 0 left of the direction) and the path's
        direction at the projection. An arc projects radially onto its own circle:
        e = d (R - rho), direction = heading + d u with u the angle turned (d = +-1, its sense)."""
        if self.curvature == 0.0:
            (ax, ay), (tx, ty) = self.start, self.tangent
            rx, ry = x - ax, y - ay
            return rx * tx + ry * ty, tx * ry - ty * rx, self.heading
        (cx, cy), radius = self.centre, 1.0 / abs(self.curvature)
        d = 1.0 if self.curvature > 0 else -1.0
        rx, ry = x - cx, y - cy
        rho = hypot(rx, ry)
        u = wrap_angle(d * (math.atan2(ry, rx) - self.start_angle)) if rho > 0 else 0.0
        return radius * u, d * (radius - rho), self.heading + d * u


def _segment_of(points, k):
    """(start, heading, length) of the straight segment from waypoint k to k + 1 (cyclic)."""
    (ax, ay), (bx, by) = points[k % len(points)], points[(k + 1) % len(points)]
    return (ax, ay), math.atan2(by - ay, bx - ax), hypot(bx - ax, by - ay)


def fillet_pieces(points, closed, radius) -> tuple:
    """The pieces of a polyline whose corners are replaced by arcs of ``radius`` (0: sharp
    corners, one straight piece per segment). The arc at a corner turning by dchi is tangent to
    both segments, starting and ending R tan(|dchi| / 2) from the waypoint (the tangent length);
    a segment shares its length between the fillets at its two ends. Lines and arcs alternate:
    continuous tangent, piecewise constant curvature."""
    n = len(points)
    segments = n if closed else n - 1
    segs = [_segment_of(points, k) for k in range(segments)]
    turns, tangents = {}, {}
    for j in (range(n) if closed else range(1, n - 1)):          # the corners: waypoint j
        dchi = wrap_angle(segs[j % segments][1] - segs[j - 1][1])
        if radius > 0 and abs(dchi) > math.pi - 1e-9:
            raise PathError(say("fillet_turns_back", radius=radius, at=j + 1))
        turns[j], tangents[j] = dchi, radius * math.tan(abs(dchi) / 2.0)
    pieces = []
    for k, ((ax, ay), chi, length) in enumerate(segs):
        i, j = k, (k + 1) % n
        t_in, t_out = tangents.get(i, 0.0), tangents.get(j, 0.0)
        straight = length - t_in - t_out
        if straight < -1e-9 * length:
            raise PathError(say("fillet_too_large", radius=radius, start=i + 1, end=j + 1, length=length,
                                t_in=t_in, t_out=t_out))
        tx, ty = math.cos(chi), math.sin(chi)
        sharp = i in turns and radius == 0.0 and turns[i] != 0.0
        if straight > 1e-9 * length:
            pieces.append(Piece((ax + t_in * tx, ay + t_in * ty), chi, straight, 0.0, sharp))
        if radius > 0 and turns.get(j, 0.0) != 0.0:
            bx, by = points[j]
            pieces.append(Piece((bx - t_out * tx, by - t_out * ty), chi,
                                radius * abs(turns[j]), math.copysign(1.0 / radius, turns[j])))
    return tuple(pieces)


@dataclass(frozen=True)
class Polyline:
    points: tuple           # ((x, y), ...), at least two (three when closed)
    closed: bool = False
    corner_radius: float = 0.0      # 0: sharp corners; > 0: every corner an arc of this radius
    #: the path's pieces in order (fillet_pieces), made from the fields above
    pieces: tuple = field(init=False, repr=False, compare=False, default=())

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float).reshape(-1, 2)
        if len(pts) < 2:
            raise PathError(f"wp_count={len(pts)} is invalid: a path needs at least 2 waypoints")
        if self.closed and len(pts) < 3:
            raise PathError(say("closed_path_too_short", count=len(pts)))
        if not np.isfinite(pts).all():
            raise PathError("waypoints must be finite")
        if not (math.isfinite(self.corner_radius) and self.corner_radius >= 0):
            raise PathError(f"corner_radius={self.corner_radius!r} is invalid: it must be finite "
                            "and >= 0")
        ends = list(range(len(pts))) if self.closed else list(range(len(pts) - 1))
        for k in ends:
            (ax, ay), (bx, by) = pts[k].tolist(), pts[(k + 1) % len(pts)].tolist()
            length = math.hypot(bx - ax, by - ay)      # Python floats: inf, not a numpy warning
            j = (k + 1) % len(pts)
            if length == 0.0:
                raise PathError(say("repeated_waypoint", j=j + 1, x=bx, y=by, k=k + 1))
            if not math.isfinite(length):
                raise PathError(say("infinite_segment", k=k + 1, ax=ax, ay=ay, j=j + 1, bx=bx, by=by,
                                    length=length))
        points = tuple(tuple(p) for p in pts.tolist())
        object.__setattr__(self, "pieces", fillet_pieces(points, self.closed,
                                                         float(self.corner_radius)))

    @property
    def segments(self) -> int:
        """The number of pieces (segments, and arcs where corners are filleted)."""
        return len(self.pieces)


@dataclass(frozen=True)
class Circle:
    centre: tuple
    radius: float
    direction: int = 1      # +1 counter-clockwise, -1 clockwise

    def __post_init__(self):
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise PathError(f"circle_radius={self.radius!r} is invalid: it must be > 0")
        if self.direction not in (-1, 1):
            raise PathError(say("circle_direction", direction=self.direction))


class LineOfSight:
    """LOS guidance along a path. State: the active segment and the path covered (polyline:
    completed segments; circle: the angle travelled). :meth:`evaluate` is free of side
    effects (the FMU's outputs); :meth:`advance` commits the sample (the FMU's doStep)."""

    def __init__(self, path, lookahead: float, switch_rule: str = "projection",
                 acceptance_radius: float = 1.0, law: str = "los", sigma: float = 0.0,
                 integral_bound: float = math.inf, integral_band: float = math.inf):
        if law not in GUIDANCE_LAWS.values():
            raise PathError(f"guidance_law={law!r} is unknown; one of {', '.join(GUIDANCE_LAWS.values())}")
        if not (math.isfinite(sigma) and sigma >= 0):
            raise PathError(f"ilos_gain={sigma!r} is invalid: it must be finite and >= 0")
        if not integral_bound > 0:
            raise PathError(f"ilos_bound={integral_bound!r} is invalid: it must be > 0")
        if not integral_band > 0:
            raise PathError(f"ilos_band={integral_band!r} is invalid: it must be > 0")
        self.law, self.sigma, self.integral_bound = law, float(sigma), float(integral_bound)
        self.integral_band = float(integral_band)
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
    def _piece(self, k) -> Piece:
        return self.path.pieces[k % self.path.segments]

    def _passed(self, k, p):
        piece = self._piece(k)
        if self.switch_rule == "projection":
            return piece.project(p[0], p[1])[0] >= piece.length
        ex, ey = piece.end
        return hypot(ex - p[0], ey - p[1]) <= self.acceptance_radius

    def _active(self, p):
        """(segments completed, length covered) after switching at p (not committed)."""
        completed, covered = self.completed, self.covered
        last = None if self.path.closed else self.path.segments - 1
        for _ in range(self.path.segments):          # at most one lap per sample
            k = completed if last is None else min(completed, last)
            if (last is not None and k == last) or not self._passed(k, p):
                break
            covered += self._piece(k).length
            completed += 1
        return completed, covered

    def _polyline(self, p, xi) -> GuidanceOutput:
        completed, covered = self._active(p)
        last = self.path.segments - 1
        k = completed if self.path.closed else min(completed, last)
        piece = self._piece(k)
        s, e, direction = piece.project(float(p[0]), float(p[1]))
        L = piece.length
        done = (not self.path.closed) and k == last and s >= L
        along = covered + min(max(s, 0.0), L)
        chi = direction - self._steer(e)
        return GuidanceOutput(xi + wrap_angle(chi - xi), e, along,
                              (k % self.path.segments) + 1, done, piece.curvature)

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
        return GuidanceOutput(xi + wrap_angle(chi - xi), e, along, 1, False,
                              c.direction / c.radius)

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
        two anti-wind-up measures: |sigma y_int| held within the bound, and conditional
        integration (Astrom and Hagglund, *Advanced PID Control*, ISA 2006, sec. 3.5): y_int is
        held while |e| >= the band. What the integral would collect on the approach to a distant
        path it would pay back as an overshoot past it; the band must exceed the offset plain
        LOS keeps against the disturbance to be removed (a slope)."""
        if abs(e) >= self.integral_band:
            return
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
            if any(self._piece(k).sharp for k in range(completed + 1, self.completed + 1)):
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
