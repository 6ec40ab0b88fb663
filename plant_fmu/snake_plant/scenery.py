"""What lies on the plant's ground, from its parameter table, as the plant puts it there: the
ground settings (friction law, patches, pegs, slope) and the pegs themselves (the single pegs,
the lattice's and the seeded field's, without those the start body would lie inside).

One path for the FMU (SnakePlant builds its model's ground with :func:`ground_settings`) and for
whatever draws a run's scene from the run's resolved parameters (``snake_system.scene``), so that
a drawing shows the pegs the plant pushed against. ``p``: {name: 1-D array} of every parameter
of the variable table (``variables.TABLE``), per-link and per-slot ones of their size.
"""
from __future__ import annotations

from .field import field_clear_of_body
from .ground import DRY_COEFFICIENTS, FRICTION_LAWS, PATCH_COEFFICIENTS, GroundSettings, Patch, lattice
from .model import SnakeModel, SnakeParameters
from .variables import MODEL_PARAMETERS


def scalars(p) -> dict:
    """The table's one-value parameters as floats."""
    return {k: float(v[0]) for k, v in p.items() if len(v) == 1}


def ground_patches(p) -> tuple:
    """The active ground patches (the first ``patch_count`` slots)."""
    one = scalars(p)
    return tuple(Patch(**{key: float(p[f"patch_{key}"][k]) for key in (
        "x_min", "x_max", "y_min", "y_max", *PATCH_COEFFICIENTS)})
        for k in range(int(one["patch_count"])))


def ground_pegs(p) -> list:
    """Every peg (x, y, r) on the ground: the first ``peg_count`` single pegs, the lattice's,
    then the seeded field's that the start body is clear of."""
    one = scalars(p)
    pegs = [(float(p["peg_x"][k]), float(p["peg_y"][k]), float(p["peg_r"][k]))
            for k in range(int(one["peg_count"]))]
    pegs += lattice(one["lattice_spacing"], one["lattice_x_min"], one["lattice_x_max"],
                    one["lattice_y_min"], one["lattice_y_max"], one["lattice_r"])
    return pegs + field_pegs(p)


def field_pegs(p) -> list:
    """The seeded field's pegs (field.py) without those the body would start inside."""
    one = scalars(p)
    if one["field_spacing"] == 0:
        return []
    start = SnakeModel(SnakeParameters(**{k: p[k].copy() for k in MODEL_PARAMETERS}))
    theta = p["theta_start"]
    x, y = start.link_positions(theta, (p["w_x_start"][0], p["w_y_start"][0]))
    return field_clear_of_body(int(one["field_seed"]), one["field_spacing"], one["field_x_min"],
                               one["field_x_max"], one["field_y_min"], one["field_y_max"],
                               one["field_r"], one["body_radius"], x.tolist(), y.tolist(),
                               list(theta), list(p["l"]), one["field_angle"])


def ground_settings(p) -> GroundSettings:
    """The ground parameters of the table as the model's GroundSettings."""
    one = scalars(p)
    return GroundSettings(law=FRICTION_LAWS[int(one["friction_law"])],
                          **{key: tuple(p[key]) for key in DRY_COEFFICIENTS}, v_stick=one["v_stick"],
                          stick_time=one["stick_time"], v_eps=one["v_eps"], g=one["g"],
                          patches=ground_patches(p), transition=one["patch_transition"],
                          pegs=tuple(ground_pegs(p)), body_radius=one["body_radius"],
                          contact_k=one["contact_k"], contact_d=one["contact_d"],
                          contact_mu=one["contact_mu"], slope=one["slope"],
                          slope_direction=one["slope_direction"],
                          coulomb_points=int(one["coulomb_points"]))
