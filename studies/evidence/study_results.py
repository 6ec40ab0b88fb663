"""The studies tier: the figures of ``make report``'s obstacle study (studies.obstacles, the same
functions and cases), the gaits over the report's fields and lattices on both grounds.

These are the fields the contact gait was tuned on: the docs say so beside every figure.
"""
from __future__ import annotations

import numpy as np

from .catalogue import CATALOGUE, MASTER, MODEL, Column, Probe, Table, grouped_specs

GAITS = {"contact gait": "contact", "paper gait": "paper"}
GROUNDS = ("isotropic", "anisotropic")
#: the records of each gait on each ground: unit, what, format
FIELDS = {"v_min": ("m/s", "lowest mean speed of a field", ".3f"), "v_median": ("m/s", "median over the fields", ".3f"),
          "v_max": ("m/s", "highest", ".3f"), "longest_jam": ("s", "longest jam of a field", ".1f"),
          "peak_force": ("N", "largest peak force on a link", ".0f")}


def obstacles(ctx) -> dict:
    """Per gait and ground over the report's ten fields: the mean forward speed (lowest, median,
    highest), the longest jam and the largest peak force on one link."""
    from studies.obstacles import cases, study_table
    table, _ = study_table(ctx.obstacle_ssp, [c for c in cases() if c.kind == "field"])
    out = {}
    for gait, key in GAITS.items():
        for ground in GROUNDS:
            rows = [r for r in table if r["gait"] == gait and r["ground"] == ground]
            v = np.array([r["mean_v"] for r in rows], float)
            prefix = f"obstacles.{key}.{ground}"
            out.update({f"{prefix}.v_min": float(np.min(v)), f"{prefix}.v_median": float(np.median(v)),
                        f"{prefix}.v_max": float(np.max(v)),
                        f"{prefix}.longest_jam": float(max(r["longest_jam"] for r in rows)),
                        f"{prefix}.peak_force": float(max(r["peak_force"] for r in rows))})
    return out


def _register() -> None:
    specs = {}
    for gait, key in GAITS.items():
        for ground in GROUNDS:
            specs.update(grouped_specs(f"obstacles.{key}.{ground}", f"{gait}, {ground}", FIELDS))
    CATALOGUE.add(Probe("obstacles", "studies", specs, MODEL + MASTER + ("studies/obstacles.py",
                                                                          "studies/sweep/*.py"), obstacles,
                        "the obstacle study of make report, the ten fields of seeds 1-10, 60 s each"))
    CATALOGUE.tables["obstacles"] = Table(
        "obstacles", "gait, ground (fields of seeds 1–10: the tuning fields)",
        (Column("lowest [m/s]", ".v_min"), Column("median [m/s]", ".v_median"), Column("highest [m/s]", ".v_max"),
         Column("longest jam [s]", ".longest_jam"), Column("peak force [N]", ".peak_force")),
        tuple((f"{gait}, {ground}", f"obstacles.{key}.{ground}") for gait, key in GAITS.items() for ground in GROUNDS),
        "studies")


_register()
