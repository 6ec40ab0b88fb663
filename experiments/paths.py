"""The experiments of path_following.ssp: the paths (a line, a filleted zig-zag, a circle, the
line across a slope), the guidance laws (integral LOS with the controller's curvature
feed-forward, and plain LOS), their sets and descriptions. ssp.wiring binds them into the
archive."""
from __future__ import annotations

import math

from .sets import _CLOSED_LOOP, SLOPE


def _waypoints(points) -> dict:
    out: dict[str, float] = {"guidance.path_type": 0, "guidance.wp_count": len(points)}
    for k, (x, y) in enumerate(points, start=1):
        out[f"guidance.wp_x[{k}]"], out[f"guidance.wp_y[{k}]"] = float(x), float(y)
    return out


_FOLLOW = {**_CLOSED_LOOP, "reference_source": 1, "guidance.lookahead": 5.0, "guidance.speed": 1.0}
#: plain LOS as it was before integral LOS and the curvature feed-forward (the *_los sets)
PLAIN_LOS = {"guidance.guidance_law": 0, "curvature_feedforward": False}
#: the best law: integral LOS (sigma 0.3 m/s, integrating within 0.75 m of the path) with the
#: controller's curvature feed-forward (docs/path-following.md, the report's comparison)
BEST_LAW = {"guidance.guidance_law": 1, "guidance.ilos_gain": 0.3, "guidance.ilos_band": 0.75,
            "curvature_feedforward": True}
#: the zig-zag's fillets: 10 m, five times the smallest turning radius at gamma_max (2.0 m) and
#: within its segments (tangent lengths 7.2 m and 10 m of 22.4 m and 28.3 m); the report's
#: comparison: 8 m and 12 m leave larger errors near the corners
ZIGZAG_CORNER_RADIUS = 10.0
_OFFSET = 2.0 * math.sqrt(2.0)      # the line y = x + 2 sqrt(2) passes 2 m from the origin
_LINE = _waypoints([(-10.0, -10.0 + _OFFSET), (150.0, 150.0 + _OFFSET)])
_ZIGZAG = _waypoints([(0, 0), (20, 10), (40, -10), (60, 10), (80, -10)])
_CIRCLE = {"guidance.path_type": 1, "guidance.circle_x": 0.0, "guidance.circle_y": 10.0,
           "guidance.circle_radius": 10.0, "guidance.circle_direction": 1}
#: the line's plane tilted 5 degrees, downhill to the right of the path (across it, -45 deg)
_ACROSS_SLOPE = {"plant.slope": SLOPE, "plant.slope_direction": -math.pi / 4}
PATH_SETS = {
    "line": {**_FOLLOW, **BEST_LAW, **_LINE},
    "zigzag": {**_FOLLOW, **BEST_LAW, **_ZIGZAG, "guidance.corner_radius": ZIGZAG_CORNER_RADIUS},
    "circle": {**_FOLLOW, **BEST_LAW, **_CIRCLE},
    "line_slope": {**_FOLLOW, **BEST_LAW, **_LINE, **_ACROSS_SLOPE},
    "line_los": {**_FOLLOW, **PLAIN_LOS, **_LINE},
    "zigzag_los": {**_FOLLOW, **PLAIN_LOS, **_ZIGZAG},
    "circle_los": {**_FOLLOW, **PLAIN_LOS, **_CIRCLE},
    "line_slope_los": {**_FOLLOW, **PLAIN_LOS, **_LINE, **_ACROSS_SLOPE},
}
_BEST = "integral LOS with curvature feed-forward"
PATH_DESCRIPTIONS = {
    "line": f"a straight line at 45 deg, 2 m to the left of the snake's start ({_BEST})",
    "zigzag": "an open zig-zag of 5 waypoints, 20 m apart in x, +-10 m in y, its corners "
              f"filleted with 10 m arcs ({_BEST})",
    "circle": f"a circle of radius 10 m around (0, 10), counter-clockwise, through the start ({_BEST})",
    "line_slope": f"the line across a 5 deg slope, downhill to the right of the path ({_BEST})",
    "line_los": "the line with plain LOS (no integral, no feed-forward)",
    "zigzag_los": "the zig-zag with sharp corners and plain LOS",
    "circle_los": "the circle with plain LOS",
    "line_slope_los": "the line across the 5 deg slope with plain LOS",
}


