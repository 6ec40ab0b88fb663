"""The experiments of obstacle_aided.ssp: the snake among pegs on ground that gives no grip, the
contact-aware gait (controller_fmu/snake_controller/contact_gait.py) against the paper's gait.
ssp.wiring binds them into the archive, whose connections also carry the plant's contact forces
to the controller.

The ground is isotropic (c_t = c_n = 1: in open space the centre of mass cannot move at all);
the pegs are a seeded Poisson-disc field (Bridson's algorithm, plant_fmu/snake_plant/field.py) of
radius 0.2 m at least 2 m apart over the region the 60 s path can cover."""
from __future__ import annotations

from .sets import _PAPER_GAIT, PEG_MAX_STEP, PEG_V_EPS

#: the study's fields: seeds 1 to 10 (the set runs the first)
FIELD_SEEDS = tuple(range(1, 11))
FIELD = {"plant.field_spacing": 2.0, "plant.field_r": 0.2, "plant.field_seed": FIELD_SEEDS[0],
         "plant.field_x_min": -20.0, "plant.field_x_max": 40.0, "plant.field_y_min": -10.0,
         "plant.field_y_max": 10.0}
ISOTROPIC = {"plant.c_t": 1.0, "plant.c_n": 1.0}
_PEG_PLANT = {"plant.v_eps": PEG_V_EPS, "plant.max_step": PEG_MAX_STEP, "plant.integrator": 1}
#: the wave's slip past the body [m/s]: omega0 = beta SLIP / link_length (contact_gait.py rule 1)
SLIP = 0.3
LINK_LENGTH = 2.0
#: the contact gait's settings (docs/obstacles.md): the serpenoid widened to alpha = 1 rad (the
#: bends must reach the pegs round a body cleared of them), its phase locked to the body, stiffer
#: joints (the body pushes off the pegs; Kd_phi 18 keeps h B Kd_phi = 1.9 below the sampled
#: loop's bound 2), a speed loop that adds slip below v* = 0.6 m/s, and a heading loop softened
#: to a proportional 0.3 (among pegs the paper's C_xi turns the body into them: the report's
#: comparison)
CONTACT_GAIT = {"gait_mode": 1, "alpha": 1.0, "beta": _PAPER_GAIT["beta"],
                "omega0": _PAPER_GAIT["beta"] * SLIP / LINK_LENGTH, "link_length": LINK_LENGTH,
                "Kp_phi": 150.0, "Kd_phi": 18.0, "outer_loop": True, "v_ref": 0.6, "xi_ref": 0.0,
                "Kp_v": 0.5, "Ki_v": 0.0, "Kd_v": 0.0, "Kp_xi": 0.3, "Ki_xi": 0.0, "Kd_xi": 0.0,
                "gamma0": 0.0}
#: the paper's open-loop gait (straight_gait) for the comparison
PAPER_OPEN_LOOP = {"gait_mode": 0, "outer_loop": False, **_PAPER_GAIT, "gamma0": 0.0}

OBSTACLE_SETS = {
    "obstacle_aided": {**ISOTROPIC, **FIELD, **_PEG_PLANT, **CONTACT_GAIT},
    "obstacle_paper_gait": {**ISOTROPIC, **FIELD, **_PEG_PLANT, **PAPER_OPEN_LOOP},
}
OBSTACLE_DESCRIPTIONS = {
    "obstacle_aided": "the contact-aware gait (gait_mode = 1) with the speed and heading loops (v* = "
                      "0.6 m/s, xi* = 0) on isotropic ground (c_t = c_n = 1) among the Poisson-disc "
                      "field of seed 1 (radius 0.2 m, 2 m apart, x -20..40 m, y -10..10 m)",
    "obstacle_paper_gait": "the paper's open-loop gait in the same field on the same ground",
}
#: how long the archive runs: the study's 60 s
OBSTACLE_STOP_TIME = 60.0
