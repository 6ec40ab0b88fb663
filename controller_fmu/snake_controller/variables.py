"""The variable table of SnakeController.fmu: its whole FMI interface, in value-reference order.

Index range ``k``: the n-1 joints (fixed at build time). Parameter defaults are the fields of
:class:`ControllerSettings` (the paper's values).
"""
from .contact_gait import GAIT_MODES
from .controller import ControllerSettings
from .fmu_table import KERNEL_CODES, Inert, InputUse, ModelExchange, State, Variable

S = ControllerSettings()
CONTACT_INPUTS = ("contact_force_t", "contact_force_n")
ALL_INPUTS = ("phi", "phi_dot", "xi", "v", "xi_ref_in", "v_ref_in", "curvature_in") + CONTACT_INPUTS
GAMMA_INPUTS = ("xi", "xi_ref_in", "curvature_in")
REFERENCE_SOURCES = {0: "parameters xi_ref, v_ref", 1: "inputs xi_ref_in, v_ref_in"}


def sizes(n_joints: int) -> dict:
    """The index ranges of the table for ``n_joints`` joints (``n``: the links, the contact inputs)."""
    return {"k": n_joints, "n": n_joints + 1}


def _setting(name, unit, description, **extra):
    return Variable(name, "parameter", unit, description, start=float(getattr(S, name)),
                    exposed=True, **extra)


TABLE = (
    Variable("phi", "input", "rad", "measured relative angle of joint {k}", start=0.0, size="k"),
    Variable("phi_dot", "input", "rad/s", "measured relative angular velocity of joint {k}",
             start=0.0, size="k"),
    Variable("xi", "input", "rad", "measured heading xi of the snake", start=0.0),
    Variable("v", "input", "m/s", "measured forward speed v of the snake", start=0.0),
    Variable("xi_ref_in", "input", "rad", "heading set-point from a connection (a guidance), used "
             "when reference_source = 1", start=float(S.xi_ref)),
    Variable("v_ref_in", "input", "m/s", "speed set-point from a connection, used when "
             "reference_source = 1", start=float(S.v_ref)),
    Variable("curvature_in", "input", "1/m", "signed curvature kappa of the path ahead (> 0 "
             "turning left; a guidance's curvature output) for the feed-forward gamma_ff; 0: none",
             start=0.0),
    Variable("u", "output", "N.m", "joint torque command u_{k} = C_phi(phi*_{k} - phi_{k})",
             size="k", depends_on=ALL_INPUTS, exposed=True),
    Variable("phi_ref", "output", "rad", "gait reference phi*_{k} of eq. (15)", size="k",
             depends_on=("phi", "v", "v_ref_in") + GAMMA_INPUTS + CONTACT_INPUTS, exposed=True),
    Variable("omega", "output", "rad/s", "gait frequency omega (output of C_v around omega0)",
             depends_on=("v", "v_ref_in"), exposed=True),
    Variable("gamma", "output", "rad", "gait offset gamma = gamma0 - C_xi(xi* - xi) + gamma_ff, "
             "within +-gamma_max", depends_on=GAMMA_INPUTS, exposed=True),
    Variable("gamma_ff", "output", "rad", "curvature feed-forward gamma_ff = -curvature_in / "
             "curvature_per_gamma (0 with curvature_feedforward off or the outer loop open)",
             depends_on=("curvature_in",), exposed=True),
    _setting("alpha", "rad", "gait amplitude alpha of eq. (14)"),
    _setting("beta", "rad", "phase lag beta between neighbouring joints, eq. (14)"),
    _setting("omega0", "rad/s", "nominal gait frequency; with the outer loop omega = omega0 + "
             "C_v(v* - v)"),
    _setting("gamma0", "rad", "nominal gait offset; with the outer loop gamma = gamma0 - "
             "C_xi(xi* - xi)"),
    _setting("v_ref", "m/s", "speed set-point v*"),
    _setting("xi_ref", "rad", "heading set-point xi*"),
    _setting("Kp_phi", "N.m/rad", "C_phi proportional gain (paper Kp1)"),
    _setting("Ki_phi", "N.m/(rad.s)", "C_phi integral gain"),
    _setting("Kd_phi", "N.m.s/rad", "C_phi derivative gain on phi_dot* - phi_dot (paper Kd1)"),
    _setting("Kp_v", "s-1.m-1", "C_v proportional gain, (rad/s) per (m/s) (paper Kp2)"),
    _setting("Ki_v", "s-1.m-1", "C_v integral gain, (rad/s) per m"),
    _setting("Kd_v", "rad.s-1/(m.s-1)", "C_v derivative gain, rad per (m/s) (paper Kd2)"),
    _setting("Kp_xi", "1", "C_xi proportional gain, rad of gamma per rad of heading error "
             "(paper Kp3)"),
    _setting("Ki_xi", "1/s", "C_xi integral gain"),
    _setting("Kd_xi", "s", "C_xi derivative gain (paper Kd3)"),
    _setting("T_f", "s", "time constant of the outer loops' derivative filter (0: plain "
             "difference)", min=0.0),
    Variable("outer_loop", "parameter", None, "true: closed loop (C_v, C_xi active); false: "
             "open-loop gait omega0, gamma0", start=S.outer_loop, type="Boolean", exposed=True),
    _setting("gamma_max", "rad", "largest turning offset |gamma| of the closed loop", min=0.0,
             min_exclusive=True),
    Variable("curvature_feedforward", "parameter", None, "true: add the turning offset gamma_ff "
             "that holds the input curvature_in without a heading error",
             start=S.curvature_feedforward, type="Boolean", exposed=True),
    _setting("curvature_per_gamma", "1/(m.rad)", "curvature of the snake's steady turn per rad "
             "of gait offset (identified from the turning gait: 1 / (12.16 m x 10 deg))", min=0.0,
             min_exclusive=True),
    Variable("reference_source", "parameter", None, "set-points from: " + ", ".join(
        f"{k} = {v}" for k, v in REFERENCE_SOURCES.items()), start=0, type="Integer", min=0,
        max=1, variability="fixed", exposed=True),
    Variable("kernel", "calculatedParameter", None, "controller step in use: " + ", ".join(
        f"{v} = {k}" for k, v in KERNEL_CODES.items()) + " (c: the compiled kernel; numpy: the "
        "reference controller, where the kernel is not built, does not load or lacks a feature; "
        "the log says why)", type="Integer", variability="fixed"),
    # the contact-aware gait (contact_gait.py; after every other row: no value reference moved)
    Variable("contact_force_t", "input", "N", "the pegs' force on link {k} along it (the plant's "
             "contact_force_t), for the contact gait", start=0.0, size="n"),
    Variable("contact_force_n", "input", "N", "the pegs' force on link {k} across it, on i e (the "
             "plant's contact_force_n), for the contact gait", start=0.0, size="n"),
    Variable("gait_mode", "parameter", None, "the gait: " + ", ".join(
        f"{k} = {v}" for k, v in GAIT_MODES.items()), start=S.gait_mode, type="Integer", min=0,
        max=max(GAIT_MODES), variability="fixed", exposed=True),
    _setting("link_length", "m", "contact gait: arc length between neighbouring joints (the plant's "
             "2 l); the wave moves back one joint per beta of phase as the body advances one "
             "link_length", min=0.0, min_exclusive=True),
    _setting("contact_relief", "rad/N", "contact gait: bend of a link away from a peg per N of its "
             "force (contact_gait.py rule 2)", min=0.0),
    _setting("contact_force_limit", "N", "contact gait: contact force past which every contact is "
             "relieved, propelling or not", min=0.0),
    _setting("reflex_max", "rad", "contact gait: largest bend of a joint by the relief reflex", min=0.0),
    _setting("jam_speed", "m/s", "contact gait: filtered forward speed below which the snake is "
             "jammed", min=0.0),
    _setting("jam_time", "s", "contact gait: time below jam_speed that is a jam", min=0.0,
             min_exclusive=True),
    _setting("jam_offset", "rad", "contact gait: turning offset added to gamma during a jam's turn "
             "(alternately + and -)"),
    _setting("jam_turn_time", "s", "contact gait: how long a jam's turn lasts", min=0.0),
    Variable("phase_following", "parameter", None, "contact gait: true: the phase follows the body "
             "(contact_gait.py rule 1, omega = beta max(v, 0) / link_length + omega0); false: "
             "omega = omega0, the paper's fixed rate, the other two rules kept",
             start=S.phase_following, type="Boolean", exposed=True),
)


def _flag(value, name, default) -> bool:
    return value(name, default) not in (0, 0.0)


#: the inert-parameter table (docs/interfaces.md; tests/test_inert_parameters.py checks it)
CONTACT_GAIT_SETTINGS = ("link_length", "contact_relief", "contact_force_limit", "reflex_max",
                         "jam_speed", "jam_time", "jam_offset", "jam_turn_time", "phase_following")
OUTER_LOOP = ("v_ref", "xi_ref", "Kp_v", "Ki_v", "Kd_v", "Kp_xi", "Ki_xi", "Kd_xi", "T_f", "gamma_max",
              "curvature_feedforward", "curvature_per_gamma", "reference_source")
INERT = (
    Inert(OUTER_LOOP, "outer_loop = false",
          lambda v: None if _flag(v, "outer_loop", 1) else
          "outer_loop = false runs the open-loop gait omega0, gamma0"),
    Inert(("v_ref", "xi_ref"), "reference_source = 1",
          lambda v: "reference_source = 1 takes the set-points from the inputs xi_ref_in, v_ref_in (in "
          "path_following.ssp the guidance's outputs: set guidance.speed for the speed)"
          if v("reference_source", 0) == 1 else None),
    Inert(("curvature_per_gamma",), "curvature_feedforward = false",
          lambda v: None if _flag(v, "curvature_feedforward", 1) else
          "curvature_feedforward = false does not use it"),
    Inert(CONTACT_GAIT_SETTINGS, "gait_mode = 0",
          lambda v: None if v("gait_mode", 0) == 1 else
          "gait_mode = 0 runs the paper's serpenoid, which has no contact reflex, jam resolution or "
          "body-locked phase"),
)


#: the input-use table (docs/interfaces.md): inputs the controller reads only under some
#: settings; a run that leaves them unconnected warns (cosim.rules.connection_warnings)
INPUT_USES = (
    InputUse(CONTACT_INPUTS, "gait_mode = 1", lambda v: v("gait_mode", 0) == 1,
             "the contact gait works from zero contact force: connect the plant's contact_force_t "
             "and contact_force_n, as obstacle_aided.ssp does"),
    InputUse(("xi_ref_in", "v_ref_in"), "reference_source = 1 with the outer loop on",
             lambda v: v("reference_source", 0) == 1 and _flag(v, "outer_loop", 1),
             "the set-points are these inputs' start values: connect a guidance, as "
             "path_following.ssp does"),
)


def _state(name, unit, text, **extra):
    return Variable(name, "local", unit, text, **extra)


#: Model Exchange (native flavour): the controller in continuous time, doStep its forward-Euler
#: twin (fmu_model.c): the gait phase, the outer loops' integrals and derivative filters
#: (dz/dt = (e - z) / T_f), the inner loop's integrals; 3 event indicators.
MODEL_EXCHANGE = ModelExchange(
    states=tuple(State(name, None, unit) for name, unit in (
        ("gait_phase", "rad/s"), ("speed_integral", "m/s"), ("speed_filter", "m/s2"),
        ("heading_integral", "rad"), ("heading_filter", "rad/s"), ("joint_integral", "rad"))),
    locals=(_state("gait_phase", "rad", "gait phase Phi of eq. (14), dPhi/dt = omega"),
            _state("speed_integral", "m", "C_v: integral of the speed error v_ref - v"),
            _state("speed_filter", "m/s", "C_v: derivative filter state z, D = (e - z) / T_f"),
            _state("heading_integral", "rad.s", "C_xi: integral of the heading error"),
            _state("heading_filter", "rad", "C_xi: derivative filter state z, D = (e - z) / T_f"),
            _state("joint_integral", "rad.s", "C_phi: integral of joint {k}'s angle error", size="k")),
    event_indicators=lambda sizes: 3,
    indicator_layout="[0] cos((xi_ref - xi) / 2): the wrapped heading error jumps by 2 pi where it "
                     "changes sign; [1], [2] gamma_max -/+ the turning offset before its limit (the "
                     "saturation's kinks); 1 in open loop.")
