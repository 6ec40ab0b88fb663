"""Seeded Poisson-disc peg fields: Bridson's algorithm (R. Bridson, "Fast Poisson disk sampling
in arbitrary dimensions", SIGGRAPH 2007 sketches) driven by a portable generator, splitmix64
(G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014).

The native FMU runs the same algorithm in C (field.c), decision for decision: the generator is
integer arithmetic modulo 2^64, its doubles the top 53 bits times 2^-53, and the algorithm uses
only +, -, *, /, sqrt, floor and comparisons of doubles (candidates are drawn in the square
[-2d, 2d]^2 and kept inside the annulus [d, 2d]: no sin or cos, whose last bits differ between C
libraries), so both flavours give the same pegs bit for bit. tests/plant_fmu/test_field.py
compares them peg by peg.

The algorithm, as both implement it: a background grid of cells of side d / sqrt(2) (at most one
point in each, so the number of cells bounds the number of pegs: the refusal of a field too dense
comes from that arithmetic, before any search); the first point uniform in the region; then,
while points are active, one picked uniformly, up to ATTEMPTS candidates around it, the first
one inside the region and at least d from every point becomes a point and active, and a point
with none is retired (the last active one takes its place).
"""
from __future__ import annotations

import math

from .errors import ModelInputError
from .messages import say

MASK = (1 << 64) - 1
#: candidates tried around an active point before it retires (Bridson's k)
ATTEMPTS = 30
#: most cells (so most pegs) a field may have: a guard against a tiny spacing over a large region
MAX_FIELD_CELLS = 4096


class SplitMix64:
    """splitmix64: a 64-bit state advanced by the golden gamma, mixed out (field.c the same)."""

    def __init__(self, seed: int):
        self.state = seed & MASK

    def next(self) -> int:
        """The next 64-bit output."""
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def uniform(self) -> float:
        """A double in [0, 1): the top 53 bits times 2^-53."""
        return (self.next() >> 11) * (1.0 / 9007199254740992.0)


def field_cells(spacing: float, x_min: float, x_max: float, y_min: float, y_max: float) -> tuple[int, int]:
    """The background grid's columns and rows (cells of side spacing / sqrt(2))."""
    cell = spacing / math.sqrt(2.0)
    return int(math.floor((x_max - x_min) / cell)) + 1, int(math.floor((y_max - y_min) / cell)) + 1


def check_field(seed, spacing, x_min, x_max, y_min, y_max, radius) -> None:
    """ModelInputError naming the value where the field cannot be made (messages.py)."""
    if not (radius > 0.0 and math.isfinite(radius)):
        raise ModelInputError(say("field_radius", radius=radius))
    if not (spacing > 2.0 * radius and math.isfinite(spacing)):
        raise ModelInputError(say("field_spacing", spacing=spacing, radius=radius))
    if not (x_max > x_min and y_max > y_min):
        raise ModelInputError(say("field_region", x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max))
    if not (x_max - x_min >= spacing and y_max - y_min >= spacing):
        raise ModelInputError(say("field_narrow", spacing=spacing, x_min=x_min, x_max=x_max, y_min=y_min,
                                  y_max=y_max))
    cells = (x_max - x_min) / (spacing / math.sqrt(2.0)) * ((y_max - y_min) / (spacing / math.sqrt(2.0)))
    if not cells <= MAX_FIELD_CELLS:
        raise ModelInputError(say("field_cells", spacing=spacing, x_min=x_min, x_max=x_max, y_min=y_min,
                                  y_max=y_max, limit=MAX_FIELD_CELLS))
    if seed < 0:
        raise ModelInputError(say("field_seed", seed=seed))


def poisson_disc(seed: int, spacing: float, x_min: float, x_max: float, y_min: float,
                 y_max: float) -> list[tuple[float, float]]:
    """The field's points, in the order the algorithm makes them (module doc)."""
    rng = SplitMix64(seed)
    cell = spacing / math.sqrt(2.0)
    gx, gy = field_cells(spacing, x_min, x_max, y_min, y_max)
    grid = [-1] * (gx * gy)
    d2 = spacing * spacing
    points: list[tuple[float, float]] = []

    def place(x: float, y: float) -> None:
        grid[int(math.floor((y - y_min) / cell)) * gx + int(math.floor((x - x_min) / cell))] = len(points)
        points.append((x, y))
        active.append(len(points) - 1)

    def free(x: float, y: float) -> bool:
        cx, cy = int(math.floor((x - x_min) / cell)), int(math.floor((y - y_min) / cell))
        for j in range(max(cy - 2, 0), min(cy + 3, gy)):
            for i in range(max(cx - 2, 0), min(cx + 3, gx)):
                k = grid[j * gx + i]
                if k >= 0 and (points[k][0] - x) * (points[k][0] - x) + (points[k][1] - y) * (points[k][1] - y) < d2:
                    return False
        return True

    active: list[int] = []
    first_x = x_min + rng.uniform() * (x_max - x_min)
    place(first_x, y_min + rng.uniform() * (y_max - y_min))
    while active:
        pick = int(rng.uniform() * len(active))
        px, py = points[active[pick]]
        for _ in range(ATTEMPTS):
            dx = (2.0 * rng.uniform() - 1.0) * (2.0 * spacing)
            dy = (2.0 * rng.uniform() - 1.0) * (2.0 * spacing)
            r2 = dx * dx + dy * dy
            x, y = px + dx, py + dy
            if d2 <= r2 <= 4.0 * d2 and x_min <= x <= x_max and y_min <= y <= y_max and free(x, y):
                place(x, y)
                break
        else:
            active[pick] = active[-1]
            active.pop()
    return points


def cos_sin(angle: float) -> tuple[float, float]:
    """cos and sin of ``angle`` from +, -, * and / alone, so that field.c's are the same bit for
    bit (a C library's cos and sin differ in the last bits): the Taylor series of angle / 16 to
    the 15th power by Horner's rule (|angle| <= pi: the remainder is below 1e-19), then four
    doublings, sin 2h = 2 sin h cos h and cos 2h = cos^2 h - sin^2 h (within 1e-15 of cos, sin)."""
    h = angle * 0.0625
    h2 = h * h
    s = h * (1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0 * (
        1.0 - h2 / 110.0 * (1.0 - h2 / 156.0 * (1.0 - h2 / 210.0)))))))
    c = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0 * (1.0 - h2 / 56.0 * (
        1.0 - h2 / 90.0 * (1.0 - h2 / 132.0 * (1.0 - h2 / 182.0 * (1.0 - h2 / 240.0)))))))
    for _ in range(4):
        s, c = 2.0 * s * c, c * c - s * s
    return c, s


def turned(points, angle: float) -> list[tuple[float, float]]:
    """The points (x, y) turned by ``angle`` about the origin (field.c turn_points the same)."""
    c, s = cos_sin(angle)
    return [(c * x - s * y, s * x + c * y) for x, y in points]


def field(seed: int, spacing: float, x_min: float, x_max: float, y_min: float, y_max: float,
          radius: float, angle: float = 0.0) -> list[tuple[float, float, float]]:
    """Pegs (x, y, r) of the seeded field, its region turned by ``angle`` about the origin; none
    for spacing 0 (checked: :func:`check_field`)."""
    if spacing == 0:
        return []
    check_field(seed, spacing, x_min, x_max, y_min, y_max, radius)
    points = poisson_disc(int(seed), spacing, x_min, x_max, y_min, y_max)
    return [(x, y, radius) for x, y in turned(points, angle)]


def field_clear_of_body(seed: int, spacing: float, x_min: float, x_max: float, y_min: float, y_max: float,
                        radius: float, body_radius: float, x, y, theta, l,
                        angle: float = 0.0) -> list[tuple[float, float, float]]:
    """The field's pegs (x, y, r) without those the body (link centres ``x``, ``y``, angles
    ``theta``, half lengths ``l`` at the start) would start inside: what the plant puts on the
    ground (the native FMU's field_points the same)."""
    from .stability import clear_of_body
    pegs = field(seed, spacing, x_min, x_max, y_min, y_max, radius, angle)
    reach = radius + body_radius
    kept = clear_of_body([(px, py, reach) for px, py, _ in pegs], list(x), list(y), list(theta), list(l))
    return [(px, py, radius) for px, py, _ in kept]
