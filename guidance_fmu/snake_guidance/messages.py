"""The guidance's refusal texts, declared once: los.py formats them (:func:`say`), the native
FMU prints the same words through the MSG_* formats generated into its kernel_layout.h
(fmu_framework.cgen.messages). Fields: ``{x!r}`` a double as repr (C: fmu_repr), ``{k:d}`` an
int, ``{x:.6g}`` a double with 6 digits; the C caller passes them in the fields' order."""
from __future__ import annotations

from .fmu_table import format_message

MESSAGES = {
    "fillet_turns_back": "corner_radius={radius!r} is impossible at waypoint {at:d}: the path turns back on itself "
                         "there (180 deg), no arc joins its segments",
    "fillet_too_large": "corner_radius={radius!r} is too large: the segment from waypoint {start:d} to {end:d} is "
                        "{length:.6g} m long, its fillets need {t_in:.6g} m at waypoint {start:d} and {t_out:.6g} m "
                        "at waypoint {end:d} (R tan(turn / 2))",
    "closed_path_too_short": "wp_count={count:d} is invalid: a closed path needs at least 3 waypoints",
    "repeated_waypoint": "wp_x[{j:d}], wp_y[{j:d}] = ({x!r}, {y!r}) equals waypoint {k:d}: consecutive waypoints "
                         "must differ",
    "infinite_segment": "waypoints {k:d} ({ax!r}, {ay!r}) and {j:d} ({bx!r}, {by!r}) are invalid: the segment "
                        "between them is {length!r} m long",
    "circle_direction": "circle_direction={direction:d} is invalid: it must be 1 (counter-clockwise) or -1 "
                        "(clockwise)",
}


def say(key: str, **values: object) -> str:
    """The message ``key`` with ``values`` in its fields (fmu_table.format_message)."""
    return format_message(MESSAGES[key], values)
