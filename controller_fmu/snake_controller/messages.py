"""The controller's warning texts, declared once: heading.py formats them (:func:`say`), the
native FMU prints the same words through the MSG_* formats generated into its kernel_layout.h
(fmu_framework.cgen.messages). Fields: ``{x:.3g}`` a double with 3 digits (C: %.3g)."""
from __future__ import annotations

from .fmu_table import format_message

MESSAGES = {
    "unreachable_curvature": "curvature_in = {kappa:.3g} 1/m (a turn of radius {radius:.3g} m) is tighter than "
                             "the snake can turn within gamma_max = {gamma_max:.3g} rad: its smallest turning "
                             "radius is {smallest:.3g} m (1 / (curvature_per_gamma gamma_max)); it will run wide",
    "contact_gait_not_me": "gait_mode=1 (the contact-aware gait) has no Model Exchange form: its jam "
                           "resolution is a timer of discrete states advanced once per communication "
                           "step; run it as co-simulation",
}


def say(key: str, **values: object) -> str:
    """The message ``key`` with ``values`` in its fields (fmu_table.format_message)."""
    return format_message(MESSAGES[key], values)
