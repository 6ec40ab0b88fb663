"""What the plant can tell from its own values before it steps: where fixed-step RK4
(``integrator`` = 0) is past its stability bound, and where a link starts inside a peg.

RK4 is stable for a linear mode x' = lambda x with h lambda inside its stability region, which
meets the negative real axis at -2.785 and the imaginary axis at +-2 sqrt(2) (Hairer and
Wanner, Solving ODEs II, Sec. IV.2, Fig. 2.1; the real bound is the root of
1 + z + z^2/2 + z^3/6 + z^4/24 = 1). The plant's stiff modes, each checked against the largest
sub-step ``max_step`` (a sub-step is h / ceil(h / max_step) <= max_step):

* viscous friction f = -c m v (eq. 1-3): lambda = -c, real;
* the regularised Coulomb law f = -mu m g cos(sigma) tanh(v / v_eps): at v = 0
  lambda = -mu g cos(sigma) / v_eps, real (the stiffest point of the law);
* a peg contact F = k delta: a link of mass m oscillates at omega = sqrt(k / m), imaginary.

The coefficients are those the friction law reads (ground.FrictionLaw.coefficients), per link
and per active patch; the largest decides. fmu_model.c checks the same, in the same order, with
the same words (messages.py: rk4_viscous, rk4_coulomb, rk4_contact, peg_overlap).
"""
from __future__ import annotations

import math

import numpy as np

from .ground import FRICTION_LAW_TABLE, PATCH_COEFFICIENTS
from .messages import say

#: RK4's stability bounds on the negative real and on the imaginary axis (HNW II, Sec. IV.2)
RK4_REAL_BOUND = 2.785293563405282
RK4_IMAG_BOUND = 2.8284271247461903
#: the coefficients whose rates the bounds take: viscous (c), kinetic Coulomb (mu)
VISCOUS = ("c_t", "c_n")
KINETIC = ("mu_t", "mu_n", "mu_f", "mu_b")


def _largest(p: dict, names) -> tuple[str, float]:
    """(name, value) of the largest of the per-link coefficients ``names`` and their active
    patch rows (first one wins a tie; links before patches, in PATCH_COEFFICIENTS order)."""
    best, value = "", -math.inf
    patches = int(p["patch_count"][0])
    for name in PATCH_COEFFICIENTS:
        if name not in names:
            continue
        for i, x in enumerate(p[name].tolist()):
            if x > value:
                best, value = f"{name}[{i + 1}]", x
        for k, x in enumerate(p[f"patch_{name}"][:patches].tolist()):
            if x > value:
                best, value = f"patch_{name}[{k + 1}]", x
    return best, value


def has_pegs(p: dict) -> bool:
    """Whether the ground has pegs (single ones, a lattice or a field)."""
    return int(p["peg_count"][0]) > 0 or float(p["lattice_spacing"][0]) > 0.0 or float(p["field_spacing"][0]) > 0.0


def rk4_warnings(p: dict) -> list[str]:
    """The warnings of the RK4 bounds the values ``p`` (table name -> array) are past; none
    with the adaptive integrator."""
    if int(p["integrator"][0]) != 0:
        return []
    h = float(p["max_step"][0])
    law = FRICTION_LAW_TABLE[int(p["friction_law"][0])]
    out = []
    viscous = [c for c in law.coefficients if c in VISCOUS]
    if viscous:
        name, c = _largest(p, viscous)
        if c * h > RK4_REAL_BOUND:
            out.append(say("rk4_viscous", max_step=h, bound=RK4_REAL_BOUND, name=name, c=c,
                           product=c * h, needed=RK4_REAL_BOUND / c))
    dry = [c for c in law.coefficients if c in KINETIC]
    if dry:
        name, mu = _largest(p, dry)
        g, v_eps = float(p["g"][0]), float(p["v_eps"][0])
        rate = mu * g * abs(math.cos(float(p["slope"][0]))) / v_eps
        if rate * h > RK4_REAL_BOUND:
            out.append(say("rk4_coulomb", max_step=h, bound=RK4_REAL_BOUND, name=name, mu=mu,
                           v_eps=v_eps, rate=rate, product=rate * h, needed=RK4_REAL_BOUND / rate))
    if has_pegs(p):
        m = p["m"].tolist()
        i = int(np.argmin(m))
        rate = math.sqrt(float(p["contact_k"][0]) / m[i])
        if rate * h > RK4_IMAG_BOUND:
            out.append(say("rk4_contact", max_step=h, bound=RK4_IMAG_BOUND, i=i + 1, rate=rate,
                           product=rate * h, needed=RK4_IMAG_BOUND / rate))
    return out


def peg_overlap(pegs, x, y, theta, l):
    """(peg, link, (x, y, reach) of the peg, distance) of the first link that starts inside a
    peg (1-based; ``pegs`` as rows x, y, reach = radius + body radius, single pegs first), or
    None. The distance is the peg centre's to the link's axis, the segment of centre (x, y),
    half length l and direction theta (as ground.GroundContact._closest measures it)."""
    for k, (px, py, reach) in enumerate(pegs):
        for i in range(len(x)):
            d = axis_distance(px, py, x[i], y[i], theta[i], l[i])
            if d < reach:
                return k + 1, i + 1, (px, py, reach), d
    return None


def axis_distance(px, py, x, y, theta, l) -> float:
    """The distance of (px, py) to a link's axis: the segment of centre (x, y), half length l
    and direction theta (fmu_model.c axis_distance the same)."""
    ex, ey = math.cos(theta), math.sin(theta)
    s = max(-l, min(l, (px - x) * ex + (py - y) * ey))
    dx, dy = px - (x + s * ex), py - (y + s * ey)
    return math.sqrt(dx * dx + dy * dy)


def clear_of_body(pegs, x, y, theta, l):
    """The pegs (x, y, reach) no link's axis starts within reach of: a field's pegs that would
    overlap the body at t = 0 are left out (field.py)."""
    return [(px, py, reach) for px, py, reach in pegs
            if all(axis_distance(px, py, x[i], y[i], theta[i], l[i]) >= reach for i in range(len(x)))]
