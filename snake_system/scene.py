"""The scene of a snake run, from its metadata alone: the body's links (half lengths, body
radius), what lies on the ground (pegs, patches, the slope) and the path the guidance followed,
as the FMUs built them from the run's resolved parameters (``meta["parameters"]``, written by
:func:`cosim.master.simulate`).

The pegs come from the plant's own code (``plant_fmu.snake_plant.scenery``: the single pegs,
the lattice and the seeded field without the pegs the start body would lie inside), the path
from the guidance's (``guidance_fmu.snake_guidance.los``: the polyline with its corners filleted
by ``corner_radius``, or the circle): the drawing shows what the run met, not a second guess.
"""
from __future__ import annotations

import math
import re

import numpy as np

from guidance_fmu.snake_guidance.los import PathError, Polyline
from plant_fmu.snake_plant.errors import ModelInputError
from plant_fmu.snake_plant.scenery import ground_patches, ground_pegs

_INDEXED = re.compile(r"^(.*)\[(\d+)\]$")
#: points per radian of a drawn arc (a fillet or the circle)
ARC_POINTS_PER_RADIAN = 16


def parameter_arrays(values: dict) -> dict:
    """{name: 1-D array} of a component's resolved parameters ({"l[2]": [value, source]}):
    per-link and per-slot names gathered by index, scalars as one-value arrays."""
    arrays: dict = {}
    for name, (value, _source) in values.items():
        match = _INDEXED.match(name)
        base, k = (match.group(1), int(match.group(2))) if match else (name, 1)
        arrays.setdefault(base, {})[k] = value
    return {base: np.array([float(slots[k]) for k in sorted(slots)]) for base, slots in arrays.items()}


def scene_of(meta: dict | None) -> dict | None:
    """The scene of a run from its metadata (None where the metadata has no plant
    parameters: a result without its .meta.json, or of another system). Keys: ``links``,
    ``half_lengths``, ``body_radius``, ``pegs`` [[x, y, r]], ``patches`` [[x_min, x_max,
    y_min, y_max]], ``slope`` [angle, downhill direction], ``path`` (None, or {"points":
    [[x, y]] drawn as the guidance follows it, "waypoints": [[x, y]]}), ``problems``: what
    could not be drawn and why."""
    plant = (meta or {}).get("parameters", {}).get("plant")
    if not plant:
        return None
    p = parameter_arrays(plant)
    problems = []
    try:
        pegs = [list(peg) for peg in ground_pegs(p)]
        patches = [[q.x_min, q.x_max, q.y_min, q.y_max] for q in ground_patches(p)]
    except (ModelInputError, KeyError, ValueError) as exc:
        pegs, patches = [], []
        problems.append(f"the ground cannot be drawn: {exc}")
    guidance = (meta or {})["parameters"].get("guidance")
    path = guidance_path(parameter_arrays(guidance), problems) if guidance else None
    return {"links": len(p["l"]), "half_lengths": p["l"].tolist(),
            "body_radius": float(p["body_radius"][0]) if "body_radius" in p else 0.0,
            "pegs": pegs, "patches": patches,
            "slope": [float(p.get("slope", [0.0])[0]), float(p.get("slope_direction", [0.0])[0])],
            "path": path, "problems": problems}


def guidance_path(g: dict, problems: list) -> dict | None:
    """The guidance's path as it follows it: {"points", "waypoints"} (None where it cannot be
    drawn: the reason goes to ``problems``)."""
    one = lambda name, default: float(g[name][0]) if name in g else default
    if one("path_type", 0.0) == 1.0:
        r, cx, cy = one("circle_radius", 10.0), one("circle_x", 0.0), one("circle_y", 10.0)
        a = np.linspace(0.0, 2.0 * math.pi, arc_samples(2.0 * math.pi))
        return {"points": np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]).tolist(),
                "waypoints": []}
    count = int(one("wp_count", 2.0))
    waypoints = list(zip(g["wp_x"][:count].tolist(), g["wp_y"][:count].tolist()))
    try:
        line = Polyline(tuple(waypoints), closed=one("closed", 0.0) == 1.0,
                        corner_radius=one("corner_radius", 0.0))
    except PathError as exc:
        problems.append(f"the path cannot be drawn: {exc}")
        return None
    return {"points": piece_points(line.pieces), "waypoints": [list(w) for w in waypoints]}


def arc_samples(turn: float) -> int:
    """The points that draw an arc of ``turn`` rad as chords of at most 1 / ARC_POINTS_PER_RADIAN."""
    return max(2, math.ceil(abs(turn) * ARC_POINTS_PER_RADIAN) + 1)


def piece_points(pieces: tuple) -> list:
    """Points along the pieces of a path, in order: a straight piece's ends, an arc sampled
    as chords of at most 1 / ARC_POINTS_PER_RADIAN rad."""
    points = []
    for piece in pieces:
        if piece.curvature == 0.0:
            points += [list(piece.start), list(piece.end)]
            continue
        (cx, cy), radius = piece.centre, 1.0 / abs(piece.curvature)
        turn = math.copysign(piece.length / radius, piece.curvature)
        a = piece.start_angle + np.linspace(0.0, turn, arc_samples(turn))
        points += np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)]).tolist()
    return points
