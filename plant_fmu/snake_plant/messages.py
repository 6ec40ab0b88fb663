"""The plant's refusal and warning texts, declared once: the numpy model and the pythonfmu
flavour format them (:func:`say`), the native FMU prints the same words through the MSG_*
formats the build generates into kernel_layout.h (fmu_framework.cgen.messages).

Every field says its kind: ``{x!r}`` a double written as repr (C: fmu_repr), ``{i:d}`` an int,
``{s:s}`` a string; the C caller passes the arguments in the fields' order."""
from __future__ import annotations

from .fmu_table import format_message

MESSAGES = {
    "link_inertia": "m[{i:d}]={m!r}, l[{i:d}]={l!r} are invalid: the link's 1/m, inertia J = m l^2/3 = {J!r} "
                    "or 1/J is not a finite positive number",
    "friction_overflow": "c_t[{i:d}]={c_t!r}, c_n[{i:d}]={c_n!r} are invalid with m[{i:d}]={m!r}, l[{i:d}]={l!r}: "
                         "the friction coefficients c m and c_n J overflow",
    "lattice_extent": "lattice extent x [{x_min!r}, {x_max!r}], y [{y_min!r}, {y_max!r}] is invalid: min must "
                      "be <= max",
    "lattice_count": "lattice_spacing={spacing!r} over x [{x_min!r}, {x_max!r}], y [{y_min!r}, {y_max!r}] gives "
                     "{count:s} pegs: at most {limit:d}",
    "slope": "slope={slope!r} is invalid: it must lie within (-pi/2, pi/2) rad, below 90 degrees",
    "field_radius": "field_r={radius!r} is invalid: a field's pegs need a radius > 0 (and finite)",
    "field_spacing": "field_spacing={spacing!r} is invalid with field_r={radius!r}: the pegs' centres must "
                     "be more than a diameter apart (field_spacing > 2 field_r, finite), else no "
                     "Poisson-disc field of them fits",
    "field_region": "field region x [{x_min!r}, {x_max!r}], y [{y_min!r}, {y_max!r}] is invalid: it is empty "
                    "(each min must be < its max)",
    "field_cells": "field_spacing={spacing!r} over x [{x_min!r}, {x_max!r}], y [{y_min!r}, {y_max!r}] is too "
                   "dense: its grid has more than {limit:d} cells (one peg at most in each): a larger spacing "
                   "or a smaller region",
    "field_narrow": "field_spacing={spacing!r} is invalid over x [{x_min!r}, {x_max!r}], y [{y_min!r}, "
                    "{y_max!r}]: the region must be at least one spacing wide and long (else it holds one "
                    "peg, or one row of them)",
    "field_seed": "field_seed={seed:d} is invalid: a seed is a whole number >= 0",
    "patch_extent": "patch_{axis:s}_min[{k:d}]={lo!r} > patch_{axis:s}_max[{k:d}]={hi!r}: a patch's min must "
                    "be <= its max",
    "stiction_points": "coulomb_points={points:d} is invalid with friction law '{law:s}': the stick-slip law "
                       "acts at the link centres (coulomb_points = 1)",
    "static_below_kinetic": "mu_s_{axis:s}[{i:d}]={static!r} is invalid: the static coefficient must be >= the "
                            "kinetic mu_{axis:s}[{i:d}]={kinetic!r} (friction law '{law:s}')",
    "patch_static_below_kinetic": "patch_mu_s_{axis:s}[{k:d}]={static!r} is invalid: the static coefficient "
                                  "must be >= the kinetic patch_mu_{axis:s}[{k:d}]={kinetic!r} (friction law "
                                  "'{law:s}')",
    "stiction_with_rk4": "friction_law={code:d} ({law:s}) with integrator=0 (rk4): the jump in force at the "
                         "stick band's edge is resolved only to first order in max_step (stick_slip_gait: 0.04 "
                         "m off after 20 s at max_step 0.01, 5 mm at 0.001); integrator=1 (dopri5, the default) "
                         "pins it down",
    "adaptive_budget_spent": "the adaptive integrator (dopri5) took its {limit:d} steps ({taken:d} accepted, "
                             "{rejected:d} rejected) and did not finish the step from t={t!r} (h={h!r}): at "
                             "rtol={rtol!r}, atol={atol!r} its error control kept the steps near {size:.3g} s "
                             "(max_step={max_step!r}), so the motion here is stiff for these tolerances "
                             "(v_eps, contact_k, stick_time); loosen rtol/atol, or set integrator = 0 (rk4) "
                             "with a small max_step",
    "adaptive_step_vanished": "the adaptive integrator (dopri5) could not meet rtol={rtol!r}, atol={atol!r} on "
                              "the step from t={t!r} (h={h!r}): after {taken:d} accepted and {rejected:d} "
                              "rejected steps its step fell below 1e-12 of h while the error estimate stayed "
                              "above the tolerance, so the right-hand side jumps or is not finite at this "
                              "state (a discontinuous ground law, an overflow)",
    "adaptive_budget": "step_size={h!r} with max_step={max_step!r} needs {steps:.3g} adaptive steps, more than "
                       "the {limit:d} one step may take (MAX_ADAPTIVE_STEPS): raise max_step above {needed!r} "
                       "or shorten the communication step",
    "rk4_viscous": "integrator=0 (rk4) with max_step={max_step!r} is past RK4's stability bound {bound!r} for "
                   "the viscous friction {name:s}={c!r} 1/s: c x max_step = {product!r}, so the run is unstable, "
                   "not only inexact: set max_step < {needed!r}, or integrator=1 (dopri5)",
    "rk4_coulomb": "integrator=0 (rk4) with max_step={max_step!r} is past RK4's stability bound {bound!r} for "
                   "the Coulomb law's rate mu g cos(slope) / v_eps = {rate!r} 1/s ({name:s}={mu!r}, "
                   "v_eps={v_eps!r}): rate x max_step = {product!r}, so slides stop short and creep: set "
                   "max_step < {needed!r}, or integrator=1 (dopri5)",
    "rk4_contact": "integrator=0 (rk4) with max_step={max_step!r} is past RK4's stability bound {bound!r} for "
                   "a peg contact's frequency sqrt(contact_k / m[{i:d}]) = {rate!r} rad/s: omega x max_step = "
                   "{product!r}, so contacts gain energy: set max_step < {needed!r}, or integrator=1 (dopri5)",
    "peg_overlap": "peg {k:d} at ({x!r}, {y!r}) with contact reach {reach!r} m (its radius + body_radius) "
                   "overlaps link {i:d} at the start: the link's axis passes {d:.3g} m from the peg's centre, "
                   "{depth:.3g} m inside; move the peg (pegs count single ones first, then the lattice's) "
                   "or the snake's start (w_x_start, w_y_start, theta_start)",
    "too_many_substeps": "step_size={h!r} with max_step={max_step!r} needs more than 1e9 sub-steps",
    "blow_up": "numerical blow-up: state {name:s}={value!r} after the step from t={t!r} (h={h!r}) with "
               "u={u:s}; the state is kept at t={t!r}",
}


def say(key: str, **values: object) -> str:
    """The message ``key`` with ``values`` in its fields (fmu_table.format_message)."""
    return format_message(MESSAGES[key], values)
