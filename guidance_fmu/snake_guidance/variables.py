"""The variable table of SnakeGuidance.fmu: its whole FMI interface, in value-reference order.

Index range ``K``: the waypoint slots (fixed at build time, default 16).
"""
from .fmu_table import Inert, ModelExchange, State, Variable
from .los import GUIDANCE_LAWS, PATH_TYPES, SWITCH_RULES

WAYPOINTS = 16


def sizes(waypoints: int = WAYPOINTS) -> dict:
    """The index ranges of the table for ``waypoints`` waypoint slots."""
    if isinstance(waypoints, bool) or not isinstance(waypoints, int) or not 2 <= waypoints <= 1024:
        raise ValueError(f"waypoints={waypoints!r} is invalid: the number of waypoint slots must be "
                         "an integer in [2, 1024]")
    return {"K": waypoints}


def _fixed(name, unit, text, start, **extra):
    return Variable(name, "parameter", unit, text, start=start, variability="fixed", exposed=True,
                    **extra)


INPUTS = ("w_x", "w_y", "xi")
TABLE = (
    Variable("w_x", "input", "m", "x of the snake's centre of mass", start=0.0),
    Variable("w_y", "input", "m", "y of the snake's centre of mass", start=0.0),
    Variable("xi", "input", "rad", "the snake's heading xi (continuous, may pass +-pi)", start=0.0),
    Variable("xi_ref", "output", "rad", "LOS heading reference xi + wrap(chi - xi), chi = gamma_p - "
             "arctan(e / lookahead): continuous, within pi of xi", depends_on=INPUTS, exposed=True),
    Variable("v_ref", "output", "m/s", "speed reference (the parameter speed)", depends_on=(),
             exposed=True),
    Variable("cross_track_error", "output", "m", "signed distance e of the centre of mass from the "
             "path, positive to the left of its direction", depends_on=("w_x", "w_y"), exposed=True),
    Variable("along_track", "output", "m", "length of path covered (projection of the centre of mass)",
             depends_on=("w_x", "w_y"), exposed=True),
    Variable("segment", "output", "1", "active path piece, 1-based (a whole number; 1 on a circle): "
             "the segments, and with corner_radius > 0 the arcs between them, in path order",
             depends_on=("w_x", "w_y"), exposed=True),
    Variable("done", "output", "1", "1 once past the end of an open path, else 0",
             depends_on=("w_x", "w_y"), exposed=True),
    Variable("curvature", "output", "1/m", "signed curvature kappa of the path at the projection "
             "of the centre of mass, > 0 turning left (0 on straight pieces)",
             depends_on=("w_x", "w_y"), exposed=True),
    _fixed("path_type", None, "path: " + ", ".join(f"{k} = {v}" for k, v in PATH_TYPES.items()), 0,
           type="Integer", min=0, max=max(PATH_TYPES)),
    _fixed("wp_count", None, "number of waypoints used (the first ones)", 2, type="Integer", min=2,
           max="K"),
    # the defaults make a valid path: a 10 m line along +x from the origin
    Variable("wp_x", "parameter", "m", "x of waypoint {k}", start=(0.0, 10.0), size="K",
             variability="fixed", exposed=True),
    Variable("wp_y", "parameter", "m", "y of waypoint {k}", start=0.0, size="K",
             variability="fixed", exposed=True),
    _fixed("closed", None, "true: the polyline closes from its last waypoint back to its first "
           "(at least 3 waypoints)", False, type="Boolean"),
    _fixed("corner_radius", "m", "radius of the arcs that replace the polyline's corners (0: sharp "
           "corners); each arc starts R tan(turn / 2) before its waypoint", 0.0, min=0.0),
    _fixed("circle_x", "m", "x of the circle's centre", 0.0),
    _fixed("circle_y", "m", "y of the circle's centre", 10.0),
    _fixed("circle_radius", "m", "radius of the circle", 10.0, min=0.0, min_exclusive=True),
    _fixed("circle_direction", None, "1: counter-clockwise, -1: clockwise", 1, type="Integer",
           min=-1, max=1),
    _fixed("lookahead", "m", "look-ahead distance Delta of the LOS law", 5.0, min=0.0,
           min_exclusive=True),
    _fixed("switch_rule", None, "waypoint switching: " + ", ".join(
        f"{k} = {v}" for k, v in SWITCH_RULES.items()) + " (when the projection passes the "
        "segment's end / within acceptance_radius of it)", 0, type="Integer", min=0,
        max=max(SWITCH_RULES)),
    _fixed("acceptance_radius", "m", "acceptance radius of the waypoint switching rule 1", 2.0,
           min=0.0, min_exclusive=True),
    Variable("speed", "parameter", "m/s", "speed reference given out as v_ref", start=1.0,
             exposed=True),
    _fixed("guidance_law", None, "guidance law: " + ", ".join(f"{k} = {v}" for k, v in GUIDANCE_LAWS.items())
           + " (integral LOS: xi_ref = gamma_p - arctan((e + sigma y_int) / Delta))", 1, type="Integer",
           min=0, max=max(GUIDANCE_LAWS)),
    _fixed("ilos_gain", "m/s", "integral gain sigma of the ILOS law (y_int is in seconds)", 0.3,
           min=0.0),
    _fixed("ilos_bound", "m", "anti-wind-up bound of the ILOS integral term sigma y_int", 5.0, min=0.0,
           min_exclusive=True),
    _fixed("ilos_band", "m", "the ILOS integral runs only while |e| < ilos_band (conditional "
           "integration: no wind-up on the approach to a distant path; it must exceed the offset "
           "plain LOS would keep against a disturbance)", 0.75, min=0.0,
           min_exclusive=True),
)


CIRCLE_PARAMETERS = ("circle_x", "circle_y", "circle_radius", "circle_direction")
POLYLINE_PARAMETERS = ("wp_count", "wp_x", "wp_y", "closed", "corner_radius", "switch_rule",
                       "acceptance_radius")
ILOS_PARAMETERS = ("ilos_gain", "ilos_bound", "ilos_band")


def _circle(value) -> bool:
    return PATH_TYPES.get(int(value("path_type", 0))) == "circle"


#: the inert-parameter table (docs/interfaces.md; tests/test_inert_parameters.py checks it)
INERT = (
    Inert(CIRCLE_PARAMETERS, "path_type = 0 (polyline)",
          lambda v: None if _circle(v) else "path_type = 0 (polyline) does not use it"),
    Inert(POLYLINE_PARAMETERS, "path_type = 1 (circle)",
          lambda v: "path_type = 1 (circle) does not use it" if _circle(v) else None),
    Inert(("wp_x", "wp_y"), "index > wp_count", None, beyond="wp_count"),
    Inert(ILOS_PARAMETERS, "guidance_law = 0 (los)",
          lambda v: None if GUIDANCE_LAWS.get(int(v("guidance_law", 1))) == "ilos" else
          "guidance_law = 0 (los) does not use it"),
)


#: Model Exchange (native flavour): the state is ILOS's integral; the switch to the next piece
#: of a polyline is an event (kernel.c los_event_indicators: LOS_INDICATORS = 3).
MODEL_EXCHANGE = ModelExchange(
    states=(State("ilos_integral", None, "1"),),
    locals=(Variable("ilos_integral", "local", "s", "ILOS integral y_int (dy_int/dt = Delta e / "
                     "((e + sigma y_int)^2 + Delta^2) while |e| < ilos_band)"),),
    event_indicators=lambda sizes: 3,
    indicator_layout="[0] the active piece's switch (projection: its length - the distance along "
                     "it; acceptance: the distance to its end - the acceptance radius; a circle: cos "
                     "of half the polar angle since the last commit); [1] ilos_band - |e| (conditional "
                     "integration); [2] ilos_bound - |sigma y_int| (anti-wind-up).")
