"""Ground contact laws of the snake plant: the forces and torques the ground puts on each link.

Extension point. A law is a class with

* ``__init__(self, params)`` — it reads the per-link parameters it needs (SnakeParameters);
* ``forces(self, e, v, theta_dot, z) -> (f, tau)`` — given each link's orientation
  ``e = exp(i theta)``, the velocity of its centre in its own frame ``v = v_t + i v_n``, its
  angular velocity and (for a law with ``uses_positions = True``; else None) the positions of
  the link centres ``z = x + i y``, the force on each link's centre as complex numbers
  ``f_x + i f_y`` (world frame) and the torque about each centre. They enter eq. (4) as ``Fcal^T f + tau`` and eq. (5)
  as ``m w_ddot = sum f`` (SnakeModel.rhs);
* ``name`` — the law's name as the plant reports it;
* optionally ``stiction = True`` and ``stick_limits(v, z) -> (2n,)``: the breakaway forces of
  the friction components (tangential of links 1..n, then normal) that are in the stick band,
  0 for the others; SnakeModel then adds the forces that hold them (stiction.py, Karnopp).

:class:`SnakeModel` takes the law as ``SnakeModel(params, ground=ViscousGround)``; the
paper's anisotropic viscous law is the default. :class:`GroundContact` adds Coulomb friction,
patches of other ground and pegs (``GroundSettings(...).law_class()`` picks the law).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import ModelInputError
from .messages import say


class ViscousGround:
    """Anisotropic viscous friction distributed uniformly along each link (paper eq. 1-3).

    Force, eq. (1)/(3): f = -Omega D_f Omega^T z_dot with D_f = diag(C_t M, C_n M), i.e. in the
    link frame f_t = -c_t m v_t and f_n = -c_n m v_n. Torque, eq. (2): the normal friction
    distributed along a link that turns about its centre, tau = -c_n J theta_dot with
    J = m l^2 / 3 (the integral of -c_n (m / 2l) s^2 theta_dot over s in [-l, l]).
    """

    name = "viscous"
    uses_positions = False

    def __init__(self, params):
        J = params.m * params.l ** 2 / 3.0
        self.D_tau = params.c_n * J                  # eq. (2): tau = -D_tau theta_dot
        self.ct_m = params.c_t * params.m            # diagonal of C_t M (eq. 3)
        self.cn_m = params.c_n * params.m            # diagonal of C_n M (eq. 3)
        self._neg_ct_m = -self.ct_m
        self._neg_cn_m = -self.cn_m
        self._neg_D_tau = -self.D_tau

    def forces(self, e, v, theta_dot, z=None):
        """(f, tau) on every link; f = e (-c_t m v_t - i c_n m v_n), tau = -c_n J theta_dot."""
        f = e * (self._neg_ct_m * v.real + 1j * (self._neg_cn_m * v.imag))
        return f, self._neg_D_tau * theta_dot

    def world_forces(self, theta, xd, yd):
        """The same force in the paper's real form, f = -Omega D_f Omega^T z_dot (eq. 1/3), as
        (f_x, f_y): the reference the complex form is tested against."""
        s, c = np.sin(theta), np.cos(theta)
        f_t = -self.ct_m * (c * xd + s * yd)
        f_n = -self.cn_m * (-s * xd + c * yd)
        return c * f_t - s * f_n, s * f_t + c * f_n


# ----------------------------------------------------------------------------- beyond the paper
#: the parts a friction law may have (FrictionLaw's flags, in order): the viscous law of eq.
#: (1)-(3), a Coulomb part (the regularised sign, or with ``stiction`` Karnopp's stick band),
#: and with ``directional`` a tangential coefficient that depends on the sliding direction
#: (snakeskin: mu_f forward, towards the head, mu_b backward)
LAW_PARTS = ("viscous", "coulomb", "stiction", "directional")
#: the bits of the kernel's packed ``flags`` (FLAG_* in the generated kernel_layout.h): the
#: parts, and ``positions`` (the link positions are used: patches, pegs, the general law),
#: bit k = 1 << k
FLAG_BITS = ("viscous", "coulomb", "positions", *LAW_PARTS[2:])


@dataclass(frozen=True)
class FrictionLaw:
    """One value of the plant parameter ``friction_law``: its code, its name, and the parts it
    has (LAW_PARTS)."""
    code: int
    name: str
    viscous: bool
    coulomb: bool
    stiction: bool
    directional: bool = False

    @property
    def coefficients(self) -> tuple[str, ...]:
        """The per-link (and per-patch) coefficients this law reads, of PATCH_COEFFICIENTS: c_t,
        c_n where it is viscous; mu_t, mu_n where it is Coulomb (mu_f, mu_b, mu_n where it is
        directional); mu_s_t, mu_s_n where it has stiction. The others have no effect."""
        used = {"c_t", "c_n"} if self.viscous else set()
        if self.coulomb:
            used |= {"mu_f", "mu_b", "mu_n"} if self.directional else {"mu_t", "mu_n"}
        if self.stiction:
            used |= {"mu_s_t", "mu_s_n"}
        return tuple(name for name in PATCH_COEFFICIENTS if name in used)

    @property
    def uses(self) -> int:
        """:attr:`coefficients` as bits of their COEF_* rows (the C table's ``uses``)."""
        return sum(1 << COEF[name] for name in self.coefficients)

    @property
    def flags(self) -> int:
        """The packed flags of this law under the general ground (which uses the positions)."""
        return sum(1 << k for k, part in enumerate(FLAG_BITS) if part == "positions" or getattr(self, part))


#: the friction laws, by code: the one table both flavours read (the C kernel through the
#: generated kernel_layout.h, FRICTION_LAW_TABLE)
FRICTION_LAW_TABLE = (FrictionLaw(0, "viscous", viscous=True, coulomb=False, stiction=False),
                      FrictionLaw(1, "coulomb", viscous=False, coulomb=True, stiction=False),
                      FrictionLaw(2, "viscous+coulomb", viscous=True, coulomb=True, stiction=False),
                      FrictionLaw(3, "stick-slip", viscous=False, coulomb=True, stiction=True),
                      FrictionLaw(4, "viscous+stick-slip", viscous=True, coulomb=True, stiction=True),
                      FrictionLaw(5, "snakeskin", viscous=False, coulomb=True, stiction=False, directional=True))
assert [law.code for law in FRICTION_LAW_TABLE] == list(range(len(FRICTION_LAW_TABLE)))
#: the laws by name, and {code: name} (the values of ``friction_law``)
LAWS_BY_NAME = {law.name: law for law in FRICTION_LAW_TABLE}
FRICTION_LAWS = {law.code: law.name for law in FRICTION_LAW_TABLE}
#: the laws with a Coulomb part, and those of them with stiction (Karnopp's stick band)
COULOMB_LAWS = tuple(law.name for law in FRICTION_LAW_TABLE if law.coulomb)
STICTION_LAWS = tuple(law.name for law in FRICTION_LAW_TABLE if law.stiction)
#: most pegs a lattice may generate (a guard against a tiny spacing over a large extent)
MAX_LATTICE_PEGS = 4096
#: most Gauss-Legendre points of the Coulomb law along a link (``coulomb_points``)
MAX_COULOMB_POINTS = 16


def stiction_with_rk4(law_code: int) -> str:
    """The warning a stick-slip law (``friction_law`` 3, 4) with fixed-step RK4 (``integrator``
    = 0) gets: the switch at the band's edge is a jump in force, which fixed steps resolve to
    first order only (measured on stick_slip_gait, docs/performance.md). fmu_model.c says the
    same words (messages.py)."""
    return say("stiction_with_rk4", code=law_code, law=FRICTION_LAWS[law_code])


@functools.cache
def gauss_legendre(points: int) -> tuple:
    """(nodes, weights / 2) of the ``points``-point Gauss-Legendre rule on [-1, 1] (numpy's
    leggauss; exact for polynomials of degree 2 points - 1). The C kernel reads the same
    numbers from the generated kernel_layout.h (plant_fmu/spec.py kernel_headers)."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    return tuple(float(x) for x in nodes), tuple(float(w) / 2.0 for w in weights)


@dataclass(frozen=True)
class Patch:
    """An axis-aligned rectangle of other ground: its coefficients replace the default ones
    for every link whose centre lies inside (blended over ``GroundSettings.transition``)."""
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    c_t: float
    c_n: float
    mu_t: float
    mu_n: float
    mu_s_t: float = 0.0
    mu_s_n: float = 0.0
    mu_f: float = 0.0
    mu_b: float = 0.0


#: the coefficients a patch replaces, in the order of GroundContact.coefficients' rows (and of
#: the packed base coefficients and patch rows of kernel.c: COEF_*, generated): the viscous
#: ones (SnakeParameters' c_t, c_n), then the dry ones (GroundSettings' per-link tuples)
PATCH_COEFFICIENTS = ("c_t", "c_n", "mu_t", "mu_n", "mu_s_t", "mu_s_n", "mu_f", "mu_b")
DRY_COEFFICIENTS = PATCH_COEFFICIENTS[2:]
#: each coefficient's row in GroundContact.coefficients
COEF = {name: k for k, name in enumerate(PATCH_COEFFICIENTS)}


@dataclass(frozen=True)
class GroundSettings:
    """Everything about the ground beyond the per-link m, l, c_t, c_n of SnakeParameters.

    ``law``: "viscous" (the paper), "coulomb", "viscous+coulomb", "stick-slip",
    "viscous+stick-slip" or "snakeskin"; ``mu_t``, ``mu_n``: Coulomb (kinetic) coefficients per
    link; ``mu_f``, ``mu_b``: the snakeskin law's forward and backward ones (instead of mu_t);
    ``mu_s_t``, ``mu_s_n``: the static ones of the stick-slip laws (>= the kinetic ones);
    ``v_stick`` [m/s]: the half width of their stick band; ``stick_time`` [s]: the time constant
    with which a stuck link's residual slip is brought to zero; ``v_eps`` [m/s]: the smoothing
    speed of the sign (Coulomb laws; the pegs' friction); ``coulomb_points``:
    the Gauss-Legendre points of the Coulomb law along each link (1: at its centre); ``g`` [m/s^2];
    ``patches``; ``transition`` [m]: width of the blend at a patch edge; ``pegs``: (x, y, r)
    rows [m]; ``body_radius`` [m]; contact stiffness ``contact_k`` [N/m], Hunt-Crossley
    damping ``contact_d`` [s/m], friction coefficient ``contact_mu``; ``slope`` [rad]: the
    plane's inclination sigma (|sigma| < pi/2), ``slope_direction`` [rad]: the downhill
    direction in the plane's x-y frame.
    """
    law: str = "viscous"
    mu_t: tuple = ()
    mu_n: tuple = ()
    mu_s_t: tuple = ()
    mu_s_n: tuple = ()
    mu_f: tuple = ()
    mu_b: tuple = ()
    v_stick: float = 1e-3
    stick_time: float = 0.01
    v_eps: float = 0.01
    g: float = 9.81
    patches: tuple = ()
    transition: float = 0.2
    pegs: tuple = ()
    body_radius: float = 0.1
    contact_k: float = 1e4
    contact_d: float = 0.5
    contact_mu: float = 0.2
    slope: float = 0.0
    slope_direction: float = 0.0
    coulomb_points: int = 1

    def is_paper(self) -> bool:
        """The paper's ground: level, viscous everywhere, nothing to push against."""
        return self.law == "viscous" and not self.patches and not self.pegs and self.slope == 0.0

    def law_class(self):
        """The class SnakeModel(params, ground=...) takes: ViscousGround for the paper's ground
        (the paper runs are bit-identical), else GroundContact with these settings."""
        if self.is_paper():
            return ViscousGround
        return functools.partial(GroundContact, settings=self)


def lattice(spacing, x_min, x_max, y_min, y_max, radius) -> list:
    """Pegs (x, y, r) at x_min + i s, y_min + j s inside [x_min, x_max] x [y_min, y_max];
    none for spacing 0."""
    if spacing == 0:
        return []
    for name, value in (("lattice_spacing", spacing), ("lattice_r", radius)):
        if not (math.isfinite(value) and value >= 0):
            raise ModelInputError(f"{name}={value!r} is invalid: it must be finite and >= 0")
    if x_max < x_min or y_max < y_min:
        raise ModelInputError(say("lattice_extent", x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max))
    # counts as floats first: an extent of 1e308 - (-1e308) or a spacing of 1e-320 gives inf
    fx, fy = (_lattice_count((hi - lo) / spacing) for lo, hi in ((x_min, x_max), (y_min, y_max)))
    if not fx * fy <= MAX_LATTICE_PEGS:
        count = f"{int(fx * fy)}" if math.isfinite(fx * fy) else "infinitely many"
        raise ModelInputError(say("lattice_count", spacing=spacing, x_min=x_min, x_max=x_max, y_min=y_min,
                                  y_max=y_max, count=count, limit=MAX_LATTICE_PEGS))
    nx, ny = int(fx), int(fy)
    return [(x_min + i * spacing, y_min + j * spacing, radius) for i in range(nx) for j in range(ny)]


def _lattice_count(ratio: float) -> float:
    """Pegs along one axis for extent / spacing = ``ratio`` (inf where that overflows)."""
    return math.floor(ratio + 1e-9) + 1.0 if math.isfinite(ratio) else math.inf


def _smooth_inside(u, width):
    """1 well inside (u >= width/2), 0 well outside (u <= -width/2), C1 smoothstep between;
    u is the signed distance into the patch along one axis."""
    if width == 0:
        return (u >= 0).astype(float)
    t = np.clip(u / width + 0.5, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class GroundContact:
    """Ground beyond the paper: a friction law, patches of other ground, pegs.

    Friction (per link, in its frame, at its centre):

    * viscous, paper eq. (1)-(3): f_t = -c_t m v_t, f_n = -c_n m v_n, tau = -c_n J theta_dot;
    * Coulomb, anisotropic, after Liljebäck, Pettersen, Stavdahl and Gravdahl, *Snake Robots:
      Modelling, Mechatronics, and Control* (Springer 2013), ch. 2: f_t = -mu_t m g sgn(v_t),
      f_n = -mu_n m g sgn(v_n), with the smooth sign tanh(v / v_eps). With ``coulomb_points`` = 1
      (the default) it acts at the link's centre, as in Liljebäck's model, and adds no torque
      about it. Distributed along the link (``coulomb_points`` = Q > 1): the load m g / (2 l)
      per unit length, the point at s in [-l, l] moving with v_t along the link and v_n + s
      theta_dot across it, so
      f_n = -mu_n m g (1 / 2l) int tanh((v_n + s theta_dot) / v_eps) ds and the torque
      tau = -mu_n m g (1 / 2l) int s tanh((v_n + s theta_dot) / v_eps) ds, by the Q-point
      Gauss-Legendre rule (s = l x_k, weights w_k / 2; Abramowitz and Stegun, *Handbook of
      Mathematical Functions*, 1964, eq. 25.4.29); f_t is uniform along the link. A link
      turning about its centre now feels the dry-friction torque; the power the rule gives,
      f . v + tau theta_dot = sum_k (w_k / 2) f_n(s_k) (v_n + s_k theta_dot) + f_t v_t, is a
      sum of dissipative terms, as the integral's;
    * viscous+coulomb: the sum;
    * stick-slip (and viscous+stick-slip): Karnopp's model (D. Karnopp, "Computer simulation
      of stick-slip friction in mechanical dynamic systems", ASME J. Dyn. Syst. Meas. Control
      107, 1985, 100-103), per component at the link centre: outside the stick band,
      |v| >= v_stick, the kinetic force -mu m g sgn(v) with the exact sign (no smoothing, no
      creep); inside it, whatever force holds the component, up to the breakaway force
      mu_s m g (``stick_limits``). The holding forces depend on the accelerations of the whole
      chain (joint constraint forces included): SnakeModel finds them with eq. (4)-(5)
      (stiction.py);
    * snakeskin: the Coulomb law with a tangential coefficient that depends on the direction
      of sliding, as a snake's ventral scales give (Hu, Nirody, Scott and Shelley, "The
      mechanics of slithering locomotion", PNAS 106, 2009, 10081-10085: forward mu_f < backward
      mu_b < transverse, about 0.11, 0.14 and 0.20): f_t = -mu m g tanh(v_t / v_eps) with
      mu = mu_f where v_t >= 0 (forward, along the link's tangent e towards the head: the
      direction the gait drives the snake) and mu_b where v_t < 0, and f_n as the Coulomb law's
      with mu_n (Hu's "transverse" is this project's normal direction), distributed along the
      link as that law's with ``coulomb_points`` > 1 (the tangential slip is uniform along it).

    Patches: the coefficients (PATCH_COEFFICIENTS) at each link's centre are the default
    ground's, replaced patch by patch (later patches win where they overlap) with the weight
    w = s_x s_y, s a C1 smoothstep over ``transition`` across each edge: the right-hand side
    stays continuous. Link i's viscous torque uses the c_n at its centre.

    Pegs (circles, radius r) against links (segments of half length l, body radius b), a
    penalty contact after Liljebäck, Pettersen and Stavdahl, "Modelling and control of
    obstacle-aided snake robot locomotion based on jam resolution", ICRA 2009: at the point
    q = p + s e of the link closest to the peg centre c (s = clip((c - p).e, -l, l)), the
    penetration delta = r + b - |q - c| > 0 gives the normal force, with Hunt-Crossley damping
    (Hunt and Crossley, J. Appl. Mech. 42, 1975: F = k delta (1 + d delta_dot), continuous at
    first touch, unlike a plain k delta + d delta_dot, whose jump there spoils the integrator's
    convergence), F_n = max(0, k delta (1 + d delta_dot)) along nu = (q - c) / |q - c|,
    delta_dot = -q_dot . nu, and the friction F_t = -mu_c F_n tanh(v_slip / v_eps) along the
    tangent i nu, v_slip = q_dot . (i nu), with q_dot = p_dot + s theta_dot (i e).

    A force F at q equals F at the centre p plus the torque s (e x F) = s Im(conj(e) F) about
    p: so it enters eq. (4) through f (as Fcal^T f) and tau, and eq. (5) through f, like the
    ground forces.

    Slope: the plane inclined at sigma, downhill along the in-plane direction delta (x, y are
    the plane's own coordinates). Gravity's component in the plane, m g sin(sigma) along
    exp(i delta), acts at every link's centre (no torque about it), and the Coulomb normal load
    is m g cos(sigma) (Liljeback et al., Snake Robots, ch. 2, with g projected on the plane's
    normal); the viscous law does not depend on the load.
    """

    uses_positions = True

    def __init__(self, params, settings: GroundSettings):
        n = params.n
        self.name = settings.law + ("+patches" if settings.patches else "") + \
            ("+pegs" if settings.pegs else "")
        if settings.law not in FRICTION_LAWS.values():
            raise ModelInputError(f"friction law {settings.law!r} is unknown; known: "
                                  f"{', '.join(FRICTION_LAWS.values())}")
        self.law = law = LAWS_BY_NAME[settings.law]
        self.viscous, self.coulomb, self.stiction = law.viscous, law.coulomb, law.stiction
        self.directional = law.directional
        self.m, self.J = params.m, params.m * params.l ** 2 / 3.0
        self.l = params.l
        self._check(settings, n)
        per_link = [np.broadcast_to(np.asarray(getattr(settings, key) or 0.0, float), (n,))
                    for key in DRY_COEFFICIENTS]
        self.base = np.array([params.c_t, params.c_n, *per_link])          # (PATCH_COEFFICIENTS, n)
        self.v_eps, self.g = settings.v_eps, settings.g
        self.v_stick, self.stick_time = settings.v_stick, settings.stick_time
        self.points = int(settings.coulomb_points)
        self.nodes, self.half_weights = gauss_legendre(self.points)
        sigma, delta = settings.slope, settings.slope_direction
        self.g_normal = settings.g * math.cos(sigma)            # per unit mass: the normal load
        self.gravity = complex(settings.g * math.sin(sigma) * math.cos(delta),   # in the plane
                               settings.g * math.sin(sigma) * math.sin(delta))
        self.patches = np.array([[p.x_min, p.x_max, p.y_min, p.y_max] for p in settings.patches])
        self.patch_values = np.array([[getattr(p, key) for key in PATCH_COEFFICIENTS]
                                      for p in settings.patches])
        self.transition = settings.transition
        self.pegs = np.array(settings.pegs, dtype=float).reshape(-1, 3)
        self._centres = self.pegs[:, 0] + 1j * self.pegs[:, 1]            # built once
        self.reach = self.pegs[:, 2] + settings.body_radius                  # contact distance
        self._by_x = np.argsort(self.pegs[:, 0], kind="stable")             # the sweep's order
        self._x_sorted = self.pegs[self._by_x, 0]
        self._box = self.l + (float(self.reach.max()) if len(self.reach) else 0.0)
        self.k, self.d, self.mu_c = settings.contact_k, settings.contact_d, settings.contact_mu

    @staticmethod
    def _check(settings, n):
        """ModelInputError naming the first setting outside its domain."""
        GroundContact._check_per_link(settings, n)
        scalars = [("v_eps", settings.v_eps, True), ("v_stick", settings.v_stick, True),
                   ("stick_time", settings.stick_time, True), ("g", settings.g, False),
                   ("patch_transition", settings.transition, False),
                   ("body_radius", settings.body_radius, False), ("contact_k", settings.contact_k, False),
                   ("contact_d", settings.contact_d, False), ("contact_mu", settings.contact_mu, False)]
        scalars += [(f"patch_{key}[{k}]", getattr(p, key), False)
                    for k, p in enumerate(settings.patches, start=1) for key in PATCH_COEFFICIENTS]
        scalars += [(f"peg_r[{k}]", r, False) for k, (_, _, r) in enumerate(settings.pegs, start=1)]
        for name, value, strict in scalars:
            if not math.isfinite(value) or value < 0 or (strict and value == 0):
                raise ModelInputError(f"{name}={value!r} is invalid: it must be finite and "
                                      f"{'> 0' if strict else '>= 0'}")
        if not (math.isfinite(settings.slope) and abs(settings.slope) < math.pi / 2):
            raise ModelInputError(say("slope", slope=settings.slope))
        q = settings.coulomb_points
        if isinstance(q, bool) or not (isinstance(q, int) and 1 <= q <= MAX_COULOMB_POINTS):
            raise ModelInputError(f"coulomb_points={q!r} is invalid: it must be an integer in "
                                  f"[1, {MAX_COULOMB_POINTS}]")
        if not math.isfinite(settings.slope_direction):
            raise ModelInputError(f"slope_direction={settings.slope_direction!r} is invalid: it "
                                  "must be finite")
        if settings.law in STICTION_LAWS:
            GroundContact._check_stiction(settings, n)
        for k, p in enumerate(settings.patches, start=1):
            for axis in ("x", "y"):
                lo, hi = getattr(p, f"{axis}_min"), getattr(p, f"{axis}_max")
                if not lo <= hi:
                    raise ModelInputError(say("patch_extent", axis=axis, k=k, lo=lo, hi=hi))

    @staticmethod
    def _check_per_link(settings, n):
        """The per-link coefficients: 1 or n entries, finite and >= 0."""
        for name in DRY_COEFFICIENTS:
            values = np.asarray(getattr(settings, name) or 0.0, float).reshape(-1)
            if values.size not in (1, n):
                raise ModelInputError(f"{name} has {values.size} entries, expected n_links={n}")
            bad = np.flatnonzero(~np.isfinite(values) | (values < 0))
            if bad.size:
                raise ModelInputError(f"{name}[{bad[0] + 1}]={float(values[bad[0]])!r} is invalid: "
                                      "it must be finite and >= 0")

    @staticmethod
    def _check_stiction(settings, n):
        """The stick-slip laws: static coefficients >= the kinetic ones (per link and per
        patch), and the centre law (coulomb_points = 1)."""
        if settings.coulomb_points != 1:
            raise ModelInputError(say("stiction_points", points=settings.coulomb_points, law=settings.law))
        for axis in ("t", "n"):
            kinetic = np.broadcast_to(np.asarray(getattr(settings, f"mu_{axis}") or 0.0, float), (n,))
            static = np.broadcast_to(np.asarray(getattr(settings, f"mu_s_{axis}") or 0.0, float), (n,))
            bad = np.flatnonzero(static < kinetic)
            if bad.size:
                i = bad[0]
                raise ModelInputError(say("static_below_kinetic", axis=axis, i=i + 1, static=static[i],
                                          kinetic=kinetic[i], law=settings.law))
            for k, p in enumerate(settings.patches, start=1):
                if getattr(p, f"mu_s_{axis}") < getattr(p, f"mu_{axis}"):
                    raise ModelInputError(say("patch_static_below_kinetic", axis=axis, k=k,
                                              static=getattr(p, f"mu_s_{axis}"), kinetic=getattr(p, f"mu_{axis}"),
                                              law=settings.law))

    # ------------------------------------------------------------------ coefficients
    def coefficients(self, z):
        """The coefficients (PATCH_COEFFICIENTS' order: c_t, c_n, mu_t, mu_n, mu_s_t, mu_s_n,
        mu_f, mu_b; COEF gives each row) at each link centre z (complex), each an (n,) array."""
        c = self.base
        if len(self.patches):
            c = c.copy()
            x, y = z.real, z.imag
            w = self.transition
            for (x0, x1, y0, y1), values in zip(self.patches, self.patch_values):
                weight = (_smooth_inside(np.minimum(x - x0, x1 - x), w)
                          * _smooth_inside(np.minimum(y - y0, y1 - y), w))
                c += weight * (values[:, None] - c)
        return c

    # ------------------------------------------------------------------ forces
    def forces(self, e, v, theta_dot, z):
        """(f, tau) on every link: friction at the centres plus the peg contacts."""
        coefficients = self.coefficients(z)
        c_t, c_n, mu_t, mu_n = (coefficients[COEF[name]] for name in ("c_t", "c_n", "mu_t", "mu_n"))
        if self.directional:                            # snakeskin: forward mu_f, backward mu_b
            mu_t = np.where(v.real >= 0.0, coefficients[COEF["mu_f"]], coefficients[COEF["mu_b"]])
        f = np.zeros(len(e), dtype=complex)
        tau = np.zeros(len(e))
        if self.viscous:
            f += e * (-(c_t * self.m) * v.real + 1j * (-(c_n * self.m) * v.imag))
            tau -= c_n * self.J * theta_dot
        if self.coulomb:
            mg = self.m * self.g_normal
            if self.stiction:                          # kinetic outside the stick band
                f += e * (-(mu_t * mg) * self.slipping_sign(v.real)
                          + 1j * (-(mu_n * mg) * self.slipping_sign(v.imag)))
            elif self.points == 1:                     # at the centre
                f += e * (-(mu_t * mg) * np.tanh(v.real / self.v_eps)
                          + 1j * (-(mu_n * mg) * np.tanh(v.imag / self.v_eps)))
            else:
                across, moment = self.distributed_sign(v.imag, theta_dot)
                f += e * (-(mu_t * mg) * np.tanh(v.real / self.v_eps) + 1j * (-(mu_n * mg) * across))
                tau -= (mu_n * mg) * (self.l * moment)
        if self.gravity:
            f += self.m * self.gravity                 # the slope's pull, at each centre
        if len(self.pegs):
            fc, tc, _ = self.contacts(e, e * v, theta_dot, z)
            f += fc
            tau += tc
        return f, tau

    def slipping_sign(self, v):
        """sgn(v) where |v| >= v_stick, 0 inside the stick band (its force is the holding one)."""
        return np.where(np.abs(v) >= self.v_stick, np.sign(v), 0.0)

    def stick_limits(self, v, z):
        """The breakaway forces mu_s m g of the components in the stick band (|v| < v_stick),
        0 for the slipping ones: tangential of links 1..n, then normal ((2n,) array)."""
        coefficients = self.coefficients(z)
        mu_s_t, mu_s_n = coefficients[COEF["mu_s_t"]], coefficients[COEF["mu_s_n"]]
        mg = self.m * self.g_normal
        return np.concatenate([np.where(np.abs(v.real) < self.v_stick, mu_s_t * mg, 0.0),
                               np.where(np.abs(v.imag) < self.v_stick, mu_s_n * mg, 0.0)])

    def distributed_sign(self, v_n, theta_dot):
        """(mean of tanh((v_n + s theta_dot) / v_eps) over s in [-l, l], the mean of s / l times
        it): the Gauss-Legendre sums of the distributed Coulomb law, point by point in the
        order kernel.c sums them."""
        across = np.zeros(len(v_n))
        moment = np.zeros(len(v_n))
        for x, half_w in zip(self.nodes, self.half_weights):
            a = np.tanh((v_n + (self.l * x) * theta_dot) / self.v_eps)
            across = across + half_w * a
            moment = moment + (half_w * x) * a
        return across, moment

    def _closest(self, e, z):
        """(s, gap, dist) of every link-peg pair (n, P): the link point q = z + s e closest to
        the peg centre c, gap = q - c and its length."""
        rel = self._centres[None, :] - z[:, None]
        s = np.clip((rel * e.conj()[:, None]).real, -self.l[:, None], self.l[:, None])
        gap = z[:, None] + s * e[:, None] - self._centres[None, :]
        return s, gap, np.abs(gap)

    def near_pairs(self, z):
        """(links, pegs): the link-peg pairs that can touch, by ascending link then peg (the
        order of a scan of every pair). A link touches only a peg whose centre lies within
        l + reach of its centre along both axes (its closest point is at most l from the
        centre); a sorted sweep in x finds those along x, and the box's y side keeps the rest.
        The box is widened past any rounding of the distance, as kernel.c's grid is."""
        box = self._box + 1e-9 * (1.0 + self._box + np.abs(z.real) + np.abs(z.imag))
        lo = np.searchsorted(self._x_sorted, z.real - box, side="left")
        hi = np.searchsorted(self._x_sorted, z.real + box, side="right")
        counts = np.maximum(hi - lo, 0)
        links = np.repeat(np.arange(len(z)), counts)
        starts = np.repeat(lo - np.cumsum(counts) + counts, counts)
        pegs = self._by_x[starts + np.arange(links.size)]
        keep = np.abs(self._centres[pegs].imag - z[links].imag) <= box[links]
        order = np.lexsort((pegs[keep], links[keep]))
        return links[keep][order], pegs[keep][order]

    def contacts(self, e, z_dot, theta_dot, z, where=False):
        """(force on each link centre, torque about it, number of active contacts) of the pegs;
        ``where``: also, per link, its contact points' positions along it weighted by the
        forces' magnitudes (the contact sensing's position; 0 without contact). Only the pairs
        that can touch are computed (near_pairs): the cost is the nearby pegs', the sums those
        of a scan of every pair."""
        i, j = self.near_pairs(z)
        rel = self._centres[j] - z[i]
        s = np.clip((rel * e.conj()[i]).real, -self.l[i], self.l[i])
        gap = z[i] + s * e[i] - self._centres[j]
        dist = np.abs(gap)
        active = dist < self.reach[j]
        if not active.any():
            empty = (np.zeros(len(e), dtype=complex), np.zeros(len(e)), 0)
            return (*empty, np.zeros(len(e))) if where else empty
        i, j, s, gap, dist = i[active], j[active], s[active], gap[active], dist[active]
        nu = gap / np.maximum(dist, 1e-12)
        q_dot = z_dot[i] + s * theta_dot[i] * (1j * e[i])
        delta = self.reach[j] - dist
        normal = np.maximum(0.0, self.k * delta * (1.0 - self.d * (q_dot * nu.conj()).real))
        slip = (q_dot * (1j * nu).conj()).real
        force = normal * nu - self.mu_c * normal * np.tanh(slip / self.v_eps) * (1j * nu)
        f = np.zeros(len(e), dtype=complex)
        tau = np.zeros(len(e))
        np.add.at(f, i, force)
        np.add.at(tau, i, s * (e[i].conj() * force).imag)
        if not where:
            return f, tau, int(i.size)
        size, moment = np.zeros(len(e)), np.zeros(len(e))
        np.add.at(size, i, np.abs(force))
        np.add.at(moment, i, s * np.abs(force))
        position = np.divide(moment, size, out=np.zeros(len(e)), where=size > 0.0)
        return f, tau, int(i.size), position

    def penalty_energy(self, z, e):
        """Sum of k delta^2 / 2 over the active contacts (the potential of the normal force)."""
        delta = np.maximum(0.0, self.reach[None, :] - self._closest(e, z)[2])
        return 0.5 * self.k * float(np.sum(delta ** 2))
