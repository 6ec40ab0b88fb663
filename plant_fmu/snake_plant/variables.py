"""The variable table of SnakePlant.fmu: its whole FMI interface, in value-reference order.

Index ranges, fixed at build time: ``n`` links, ``n-1`` joints, ``K`` ground patches and ``P``
pegs. Defaults come from the model (:data:`SnakeParameters.DEFAULTS`, :data:`MAX_STEP`,
:class:`GroundSettings`).
"""
import math

from .fmu_table import KERNEL_CODES, Inert, ModelExchange, State, Variable
from .ground import FRICTION_LAW_TABLE, FRICTION_LAWS, MAX_COULOMB_POINTS, PATCH_COEFFICIENTS, GroundSettings
from .model import ATOL, INTEGRATORS, MAX_STEP, RTOL, RTOL_MIN, SnakeParameters

P = SnakeParameters.DEFAULTS
G = GroundSettings()
PATCHES, PEGS = 4, 32          # default build-time slots
MU_T, MU_N = 0.1, 0.5          # default Coulomb coefficients (normal > tangential: propulsion)
MU_S_T, MU_S_N = 0.15, 0.6     # default static coefficients of the stick-slip laws
MU_F, MU_B = 0.11, 0.14        # snakeskin's forward and backward coefficients (Hu et al., PNAS 2009)


def sizes(n_links: int, patches: int = PATCHES, pegs: int = PEGS) -> dict:
    """The index ranges of the table for n links and the build-time patch and peg slots."""
    for name, value in (("patches", patches), ("pegs", pegs)):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 1024:
            raise ValueError(f"{name}={value!r} is invalid: the number of build-time slots must "
                             "be an integer in [0, 1024]")
    return {"n": n_links, "n-1": n_links - 1, "K": patches, "P": pegs}


def _patch(key, unit, text, **extra):
    return Variable(f"patch_{key}", "parameter", unit, f"{text} of ground patch {{k}}", start=0.0,
                    size="K", variability="fixed", exposed=True, **extra)


def _fixed(name, unit, text, start, **extra):
    return Variable(name, "parameter", unit, text, start=start, variability="fixed", exposed=True,
                    **extra)


TABLE = (
    Variable("u", "input", "N.m", "motor torque of joint {k} (+ on link {k}, - on link {k1})",
             start=0.0, size="n-1"),
    Variable("theta", "output", "rad", "absolute angle of link {k} to the x axis", size="n",
             depends_on=()),
    Variable("theta_dot", "output", "rad/s", "angular velocity of link {k}", size="n",
             depends_on=()),
    Variable("phi", "output", "rad", "relative angle theta_{k} - theta_{k1} of joint {k}",
             size="n-1", depends_on=(), exposed=True),
    Variable("phi_dot", "output", "rad/s", "relative angular velocity of joint {k}", size="n-1",
             depends_on=()),
    Variable("xi", "output", "rad", "heading xi = mean(theta)", depends_on=(), exposed=True),
    Variable("v", "output", "m/s", "forward speed v = w_x_dot cos(xi) + w_y_dot sin(xi)",
             depends_on=(), exposed=True),
    Variable("w_x", "output", "m", "x of the centre of mass", depends_on=(), exposed=True),
    Variable("w_y", "output", "m", "y of the centre of mass", depends_on=(), exposed=True),
    Variable("w_x_dot", "output", "m/s", "x velocity of the centre of mass", depends_on=(),
             exposed=True),
    Variable("w_y_dot", "output", "m/s", "y velocity of the centre of mass", depends_on=(),
             exposed=True),
    Variable("x", "output", "m", "x of the centre of link {k}", size="n", depends_on=(),
             exposed=True),
    Variable("y", "output", "m", "y of the centre of link {k}", size="n", depends_on=(),
             exposed=True),
    Variable("power", "output", "W", "mechanical power of the motors, sum u_i phi_dot_i",
             depends_on=("u",), exposed=True),
    Variable("contact_force_x", "output", "N", "x of the total force of the pegs on the snake",
             depends_on=(), exposed=True),
    Variable("contact_force_y", "output", "N", "y of the total force of the pegs on the snake",
             depends_on=(), exposed=True),
    Variable("contact_count", "output", "1", "number of active link-peg contacts (a whole number)",
             depends_on=(), exposed=True),
    # steps_taken and steps_rejected stay adjacent: SnakePlant writes them as one slice
    Variable("steps_taken", "output", "1", "internal integration steps taken so far (a whole "
             "number)", depends_on=(), exposed=True),
    Variable("steps_rejected", "output", "1", "adaptive steps rejected by the error control so far "
             "(a whole number)", depends_on=(), exposed=True),
    Variable("kernel", "calculatedParameter", None, "plant step in use: " + ", ".join(
        f"{v} = {k}" for k, v in KERNEL_CODES.items()) + " (c: the compiled kernel; numpy: the "
        "reference model, where the kernel is not built, does not load or lacks a feature; the "
        "log says why)", type="Integer", variability="fixed"),
    Variable("m", "parameter", "kg", "mass of link {k}", start=P["m"], min=0.0,
             min_exclusive=True, size="n", variability="fixed", exposed=True),
    Variable("l", "parameter", "m", "HALF length of link {k}", start=P["l"], min=0.0,
             min_exclusive=True, size="n", variability="fixed", exposed=True),
    Variable("c_t", "parameter", "1/s", "tangential viscous friction per unit mass, link {k}",
             start=P["c_t"], min=0.0, size="n", variability="fixed", exposed=True),
    Variable("c_n", "parameter", "1/s", "normal viscous friction per unit mass, link {k}",
             start=P["c_n"], min=0.0, size="n", variability="fixed", exposed=True),
    Variable("theta_start", "parameter", "rad", "initial theta[{k}]", start=0.0, size="n",
             variability="fixed"),
    Variable("theta_dot_start", "parameter", "rad/s", "initial theta_dot[{k}]", start=0.0,
             size="n", variability="fixed"),
    Variable("w_x_start", "parameter", "m", "initial x of the centre of mass", start=0.0,
             variability="fixed"),
    Variable("w_y_start", "parameter", "m", "initial y of the centre of mass", start=0.0,
             variability="fixed"),
    Variable("w_x_dot_start", "parameter", "m/s", "initial x velocity of the centre of mass",
             start=0.0, variability="fixed"),
    Variable("w_y_dot_start", "parameter", "m/s", "initial y velocity of the centre of mass",
             start=0.0, variability="fixed"),
    Variable("max_step", "parameter", "s", "largest internal step inside doStep (rk4: a step h "
             "takes ceil(h/max_step) sub-steps; dopri5: the bound of its adaptive step)",
             start=MAX_STEP, min=1e-6, variability="fixed", exposed=True),
    _fixed("integrator", None, "the plant's integrator: " + ", ".join(
        f"{k} = {v}" for k, v in INTEGRATORS.items()) + " (dopri5: Dormand-Prince 5(4) under "
        "error control, rtol and atol; rk4: fixed steps of at most max_step)", 1, type="Integer",
        min=0, max=max(INTEGRATORS)),
    _fixed("rtol", "1", "relative tolerance of the adaptive integrator (at least 100 eps = "
           f"{RTOL_MIN!r}: below it the error estimate is rounding)", RTOL, min=RTOL_MIN),
    _fixed("atol", "1", "absolute tolerance of the adaptive integrator (the state's units: rad, "
           "rad/s, m, m/s)", ATOL, min=0.0, min_exclusive=True),
    # ---- ground beyond the paper (ground.py): friction law, patches, pegs
    _fixed("friction_law", None, "ground friction law: " + ", ".join(
        f"{k} = {v}" for k, v in FRICTION_LAWS.items()) + " (0: the paper's eq. 1-3; stick-slip: "
        "Karnopp's, static mu_s below v_stick, kinetic mu beyond)", 0,
        type="Integer", min=0, max=max(FRICTION_LAWS)),
    Variable("mu_t", "parameter", "1", "tangential Coulomb friction coefficient, link {k}",
             start=MU_T, min=0.0, size="n", variability="fixed", exposed=True),
    Variable("mu_n", "parameter", "1", "normal Coulomb friction coefficient, link {k}",
             start=MU_N, min=0.0, size="n", variability="fixed", exposed=True),
    Variable("mu_s_t", "parameter", "1", "tangential static friction coefficient, link {k} "
             "(stick-slip laws; >= mu_t)", start=MU_S_T, min=0.0, size="n", variability="fixed",
             exposed=True),
    Variable("mu_s_n", "parameter", "1", "normal static friction coefficient, link {k} "
             "(stick-slip laws; >= mu_n)", start=MU_S_N, min=0.0, size="n", variability="fixed",
             exposed=True),
    Variable("mu_f", "parameter", "1", "forward Coulomb coefficient of the snakeskin law (sliding "
             "towards the head), link {k}", start=MU_F, min=0.0, size="n", variability="fixed", exposed=True),
    Variable("mu_b", "parameter", "1", "backward Coulomb coefficient of the snakeskin law, link {k}",
             start=MU_B, min=0.0, size="n", variability="fixed", exposed=True),
    _fixed("v_stick", "m/s", "half width of the stick band of the stick-slip laws: a slip below "
           "it is held, up to the breakaway force mu_s m g", G.v_stick, min=0.0, min_exclusive=True),
    _fixed("stick_time", "s", "time constant with which a held link's residual slip is brought "
           "to zero (stick-slip laws)", G.stick_time, min=0.0, min_exclusive=True),
    _fixed("v_eps", "m/s", "smoothing speed of the Coulomb sign, tanh(v/v_eps)", G.v_eps,
           min=0.0, min_exclusive=True),
    _fixed("coulomb_points", None, "Gauss-Legendre points of the Coulomb law along each link (1: "
           "at its centre, no dry-friction torque; up to 16: distributed, with the torque of a "
           "turning link)", G.coulomb_points, type="Integer", min=1, max=MAX_COULOMB_POINTS),
    _fixed("g", "m/s2", "gravitational acceleration (Coulomb normal load m g)", G.g, min=0.0),
    _fixed("patch_count", None, "number of active ground patches (the first ones)", 0,
           type="Integer", min=0, max="K"),
    _patch("x_min", "m", "lower x"), _patch("x_max", "m", "upper x"),
    _patch("y_min", "m", "lower y"), _patch("y_max", "m", "upper y"),
    _patch("c_t", "1/s", "tangential viscous friction per unit mass", min=0.0),
    _patch("c_n", "1/s", "normal viscous friction per unit mass", min=0.0),
    _patch("mu_t", "1", "tangential Coulomb coefficient", min=0.0),
    _patch("mu_n", "1", "normal Coulomb coefficient", min=0.0),
    _patch("mu_s_t", "1", "tangential static coefficient (stick-slip laws)", min=0.0),
    _patch("mu_s_n", "1", "normal static coefficient (stick-slip laws)", min=0.0),
    _patch("mu_f", "1", "forward coefficient (snakeskin law)", min=0.0),
    _patch("mu_b", "1", "backward coefficient (snakeskin law)", min=0.0),
    _fixed("patch_transition", "m", "width of the smooth blend across a patch edge (0: a step)",
           G.transition, min=0.0),
    _fixed("peg_count", None, "number of active single pegs (the first ones)", 0,
           type="Integer", min=0, max="P"),
    Variable("peg_x", "parameter", "m", "x of the centre of peg {k}", start=0.0, size="P",
             variability="fixed", exposed=True),
    Variable("peg_y", "parameter", "m", "y of the centre of peg {k}", start=0.0, size="P",
             variability="fixed", exposed=True),
    Variable("peg_r", "parameter", "m", "radius of peg {k}", start=0.0, min=0.0, size="P",
             variability="fixed", exposed=True),
    _fixed("lattice_spacing", "m", "spacing of a square lattice of pegs (0: no lattice)", 0.0,
           min=0.0),
    _fixed("lattice_x_min", "m", "x of the lattice's first column", 0.0),
    _fixed("lattice_x_max", "m", "x bound of the lattice's last column", 0.0),
    _fixed("lattice_y_min", "m", "y of the lattice's first row", 0.0),
    _fixed("lattice_y_max", "m", "y bound of the lattice's last row", 0.0),
    _fixed("lattice_r", "m", "radius of the lattice's pegs", 0.0, min=0.0),
    _fixed("body_radius", "m", "radius of the body around each link's axis (peg contact)",
           G.body_radius, min=0.0),
    _fixed("contact_k", "N/m", "penalty stiffness of a link-peg contact", G.contact_k, min=0.0),
    _fixed("contact_d", "s/m", "Hunt-Crossley damping of a link-peg contact, F = k delta (1 + "
           "contact_d delta_dot)", G.contact_d, min=0.0),
    _fixed("contact_mu", "1", "Coulomb friction coefficient at a link-peg contact",
           G.contact_mu, min=0.0),
    _fixed("slope", "rad", "inclination sigma of the ground plane, |sigma| < pi/2 (gravity's pull m g "
           "sin(sigma) downhill on every link, Coulomb normal load m g cos(sigma))", G.slope),
    _fixed("slope_direction", "rad", "downhill direction of the sloped plane, from the x axis",
           G.slope_direction),
    # contact sensing, per link (after every other row: no value reference moved when they came)
    Variable("contact_force_t", "output", "N", "the pegs' force on link {k} along it: its component "
             "on e = exp(i theta_{k}) (the link's frame)", size="n", depends_on=(), exposed=True),
    Variable("contact_force_n", "output", "N", "the pegs' force on link {k} across it: its component "
             "on i e (the link's frame)", size="n", depends_on=(), exposed=True),
    Variable("contact_position", "output", "m", "where along link {k} the pegs touch it, from its "
             "centre along e: the contact points' positions weighted by the contact forces' "
             "magnitudes, within +-l[{k}] (0 without contact)", size="n", depends_on=(), exposed=True),
    # a seeded Poisson-disc field of pegs (field.py; after every other row, as above)
    _fixed("field_spacing", "m", "least distance between the centres of a seeded Poisson-disc field's "
           "pegs (Bridson's algorithm, field.py; 0: no field); > 2 field_r", 0.0, min=0.0),
    _fixed("field_r", "m", "radius of the field's pegs", 0.0, min=0.0),
    _fixed("field_seed", None, "seed of the field (a whole number: the same seed, the same pegs in "
           "both flavours)", 0, type="Integer", min=0),
    _fixed("field_x_min", "m", "x bound of the field's region (its pegs lie within it)", 0.0),
    _fixed("field_x_max", "m", "x bound of the field's region", 0.0),
    _fixed("field_y_min", "m", "y bound of the field's region", 0.0),
    _fixed("field_y_max", "m", "y bound of the field's region", 0.0),
    _fixed("field_angle", "rad", "the field turned by this angle about the origin: its region is "
           "field_x_min..field_x_max along the direction field_angle and field_y_min..field_y_max "
           "across it (field.py turned)", 0.0, min=-math.pi, max=math.pi),
)

#: the model's parameters (SnakeParameters fields), as rows of the table
MODEL_PARAMETERS = tuple(SnakeParameters.DEFAULTS)


# ---- the inert-parameter table: what has no effect under which settings (docs/interfaces.md;
# tests/test_inert_parameters.py sets each on every shipped set where it applies and checks the
# outputs are bit for bit the same)
def _law(value):
    return FRICTION_LAW_TABLE[int(value("friction_law", 0))]


def _unread_by_law(coefficient: str) -> Inert:
    users = [f"{law.code}" for law in FRICTION_LAW_TABLE if coefficient in law.coefficients]

    def reason(value):
        law = _law(value)
        return None if coefficient in law.coefficients else \
            f"friction_law = {law.code} ({law.name}) does not read {coefficient}"
    return Inert((coefficient, f"patch_{coefficient}"), f"friction_law not in {{{', '.join(users)}}}",
                 reason)


def _pegs(value) -> bool:
    return value("peg_count", 0) > 0 or value("lattice_spacing", 0.0) > 0.0 or value("field_spacing", 0.0) > 0.0


def _when(test, why):
    return lambda value: why if test(value) else None


PATCH_ROWS = tuple(f"patch_{key}" for key in ("x_min", "x_max", "y_min", "y_max", *PATCH_COEFFICIENTS))
LATTICE = ("lattice_x_min", "lattice_x_max", "lattice_y_min", "lattice_y_max", "lattice_r")
FIELD = ("field_r", "field_seed", "field_x_min", "field_x_max", "field_y_min", "field_y_max", "field_angle")
CONTACT = ("body_radius", "contact_k", "contact_d", "contact_mu")
INERT = (
    *(_unread_by_law(c) for c in PATCH_COEFFICIENTS),
    Inert(("v_stick", "stick_time"), "a friction law without stiction",
          _when(lambda v: not _law(v).stiction, "the friction law has no stiction")),
    Inert(("coulomb_points",), "a friction law without a Coulomb part",
          _when(lambda v: not _law(v).coulomb, "the friction law has no Coulomb part")),
    Inert(("v_eps",), "no Coulomb part and no pegs",
          _when(lambda v: not _law(v).coulomb and not _pegs(v),
                "neither the friction law (no Coulomb part) nor a peg contact (no pegs) smooths a sign")),
    Inert(("g",), "no Coulomb part and slope = 0",
          _when(lambda v: not _law(v).coulomb and v("slope", 0.0) == 0.0,
                "nothing weighs: no Coulomb part (normal load) and slope = 0")),
    Inert(("rtol", "atol"), "integrator = 0 (rk4)",
          _when(lambda v: v("integrator", 1) == 0, "integrator = 0 (rk4) takes fixed steps")),
    Inert(("patch_transition",), "patch_count = 0",
          _when(lambda v: v("patch_count", 0) == 0, "patch_count = 0: no patch has an edge")),
    Inert(PATCH_ROWS, "index > patch_count", None, beyond="patch_count"),
    Inert(("peg_x", "peg_y", "peg_r"), "index > peg_count", None, beyond="peg_count"),
    Inert(LATTICE, "lattice_spacing = 0",
          _when(lambda v: v("lattice_spacing", 0.0) == 0.0, "lattice_spacing = 0: no lattice")),
    Inert(FIELD, "field_spacing = 0",
          _when(lambda v: v("field_spacing", 0.0) == 0.0, "field_spacing = 0: no field")),
    Inert(CONTACT, "no pegs (peg_count = 0, lattice_spacing = 0 and field_spacing = 0)",
          _when(lambda v: not _pegs(v), "no pegs (peg_count = 0, lattice_spacing = 0, field_spacing = 0)")),
    Inert(("slope_direction",), "slope = 0",
          _when(lambda v: v("slope", 0.0) == 0.0, "slope = 0: the plane has no downhill direction")),
)


#: Model Exchange (native flavour): the state vector is the kernel's q = (theta, theta_dot, w,
#: w_dot) of eq. (4)-(6), held by the outputs of those names; the event indicators are
#: kernel.c's snake_event_indicators: 4 per link (the stick band's two edges, the snakeskin
#: switch, the nearest lattice peg) and one per link for each peg slot and each patch slot.
MODEL_EXCHANGE = ModelExchange(
    states=(State("theta", "theta_dot"), State("theta_dot", None, "rad/s2"), State("w_x", "w_x_dot"),
            State("w_y", "w_y_dot"), State("w_x_dot", None, "m/s2"), State("w_y_dot", None, "m/s2")),
    event_indicators=lambda sizes: sizes["n"] * (4 + sizes["P"] + sizes["K"]),
    indicator_layout="for link i of n: [i], [n+i] |v_t| - v_stick and |v_n| - v_stick (the stick "
                     "band's edges, stick-slip laws); [2n+i] v_t (the snakeskin law's forward/backward "
                     "switch); [(3+j)n+i] the gap to single peg slot j (contact onset); [(3+P)n+i] the "
                     "least gap to the lattice's and the field's pegs (their first contact onset: a second "
                     "such peg touched while one is held is not an event; the contact force is continuous at "
                     "onset, so the integrator's error control still sees it); [(4+P+k)n+i] inside "
                     "patch slot k (only where patch edges are sharp, patch_transition = 0). Viscous "
                     "and regularised Coulomb laws are smooth: their indicators stay 1.")
