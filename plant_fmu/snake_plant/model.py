"""Planar n-link snake robot on a plane with anisotropic viscous friction.

Pure numpy: no FMI here. This is the model of Saito, Fukaya and Iwasaki, *Serpentine
locomotion with robotic snakes*, IEEE CSM 22(1), 2002; equation numbers are those of the paper
reproduced (Nguyen Van Phuoc, *Modeling and control of snake robots*). This module owns the
plant's equations, its defaults (:data:`SnakeParameters.DEFAULTS`, :data:`MAX_STEP`) and its
outputs (:class:`OutputMap`); the FMU shell only maps them to value references.

Conventions
-----------
* Link ``i`` (0-based in code, 1-based in the FMU interface) has mass ``m[i]``, HALF length
  ``l[i]``, moment of inertia ``J[i] = m[i] l[i]^2 / 3`` about its centre, absolute angle
  ``theta[i]``. Link ``i+1`` lies ahead of link ``i``; the last link is the head.
* Joint ``i`` joins links ``i`` and ``i+1``; ``phi = D theta`` (``phi_i = theta_i - theta_{i+1}``).
  Motor torque ``u_i`` acts ``+u_i`` on link ``i`` and ``-u_i`` on link ``i+1``: ``D^T u``.
* State vector ``q = [theta (n), theta_dot (n), w (2), w_dot (2)]`` with ``w`` the centre of mass.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .errors import ModelInputError
from .ground import ViscousGround
from .messages import say
from .stiction import EPSILON, solve_box_qp

MIN_LINKS = 2
MAX_LINKS = 64
#: default largest internal step inside one communication step [s] (RK4's sub-step; the
#: bound of the adaptive step)
MAX_STEP = 0.01
#: the integrators of the plant parameter ``integrator``
INTEGRATORS = {0: "rk4", 1: "dopri5"}
#: default tolerances of the adaptive integrator (the norm of HNW I eq. II.4.11)
RTOL, ATOL = 1e-9, 1e-11
#: the smallest rtol the error control can honour: 100 eps (below it the error estimate of a
#: step is rounding, HNW I Sec. II.4)
RTOL_MIN = 100 * sys.float_info.epsilon
#: most adaptive steps in one communication step: past it the step fails, naming the cause
MAX_ADAPTIVE_STEPS = 100_000
#: Dormand-Prince RK5(4)7M: stage coefficients a_jm and the error weights b_m - b*_m
DP_A = ((), (1 / 5,), (3 / 40, 9 / 40), (44 / 45, -56 / 15, 32 / 9),
        (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
        (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
        (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
DP_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)

try:  # numpy's solve gufunc without the Python-level checks of np.linalg.solve (4x faster
    # for 6x6); F is symmetric positive definite, so the checks buy nothing here.
    from numpy.linalg._umath_linalg import solve1 as _solve
except ImportError:  # pragma: no cover - other numpy layouts
    _solve = np.linalg.solve


def difference_matrix(n: int) -> np.ndarray:
    """D in R^{(n-1) x n}: D[i, i] = 1, D[i, i+1] = -1 (so that phi = D theta)."""
    D = np.zeros((n - 1, n))
    idx = np.arange(n - 1)
    D[idx, idx] = 1.0
    D[idx, idx + 1] = -1.0
    return D


def addition_matrix(n: int) -> np.ndarray:
    """A in R^{(n-1) x n}: A[i, i] = 1, A[i, i+1] = 1."""
    return np.abs(difference_matrix(n))


def check_link_count(n) -> int:
    """``n`` as an int, or ModelInputError unless it is an integer in [MIN_LINKS, MAX_LINKS]."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not MIN_LINKS <= n <= MAX_LINKS:
        raise ModelInputError(
            f"n_links={n!r} is invalid: the number of links must be an integer in "
            f"[{MIN_LINKS}, {MAX_LINKS}]")
    return int(n)


@dataclass(frozen=True)
class SnakeParameters:
    """Per-link physical parameters (SI units).

    m: mass [kg] (> 0); l: HALF length [m] (> 0); c_t, c_n: tangential / normal viscous
    friction coefficients per unit mass [1/s] (>= 0). Serpentine motion needs c_n >> c_t.
    """

    m: np.ndarray
    l: np.ndarray
    c_t: np.ndarray
    c_n: np.ndarray

    #: the paper's snake (Section III-V): m_i = 1 kg, l_i = 1 m, c_t = 0.1 1/s, c_n = 10 1/s
    DEFAULTS: ClassVar[dict] = {"m": 1.0, "l": 1.0, "c_t": 0.1, "c_n": 10.0}

    @classmethod
    def uniform(cls, n: int, **values) -> SnakeParameters:
        """Every link alike: the paper's values (:data:`DEFAULTS`) unless given."""
        n = check_link_count(n)
        unknown = set(values) - set(cls.DEFAULTS)
        if unknown:
            raise ModelInputError(f"unknown snake parameter(s): {', '.join(sorted(unknown))}")
        return cls(**{k: np.full(n, float(values.get(k, v))) for k, v in cls.DEFAULTS.items()})

    def __post_init__(self):
        arrays = {}
        for name in self.DEFAULTS:
            arrays[name] = np.array(getattr(self, name), dtype=float).reshape(-1)
            object.__setattr__(self, name, arrays[name])
        n = check_link_count(arrays["m"].size)
        for name, value in arrays.items():
            if value.size != n:
                raise ModelInputError(f"{name} has {value.size} entries, expected n_links={n}")
            for i, v in enumerate(value):
                bad = (not np.isfinite(v)) or (v <= 0.0 if name in ("m", "l") else v < 0.0)
                if bad:
                    bound = "> 0" if name in ("m", "l") else ">= 0"
                    raise ModelInputError(
                        f"{name}[{i + 1}]={float(v)!r} is invalid: it must be finite and {bound}")
        self._check_derived(arrays)

    @staticmethod
    def _check_derived(arrays):
        """The constants eq. (4)-(6) divide by, 1/m_i and 1/J_i with J_i = m_i l_i^2 / 3, must be
        finite (m = 1e-320 passes "> 0" but 1/m overflows; l = 1e200 makes J overflow)."""
        rows = zip(arrays["m"].tolist(), arrays["l"].tolist(), arrays["c_t"].tolist(),
                   arrays["c_n"].tolist())
        for i, (m, l, c_t, c_n) in enumerate(rows, start=1):
            J = m * l * l / 3.0
            if not all(math.isfinite(x) and x > 0.0 for x in (1.0 / m, J, 1.0 / J if J else 0.0)):
                raise ModelInputError(say("link_inertia", i=i, m=m, l=l, J=J))
            # eq. (2)-(3): C_t M, C_n M and C_n J
            if not all(math.isfinite(x) for x in (c_t * m, c_n * m, c_n * J)):
                raise ModelInputError(say("friction_overflow", i=i, c_t=c_t, c_n=c_n, m=m, l=l))

    @property
    def n(self) -> int:
        """The number of links."""
        return self.m.size


class SnakeModel:
    """Equations of motion (4)-(6) of the snake, with constant matrices built once.

    Constant (eq. 6 notation): N = M^-1 D^T (D M^-1 D^T)^-1 A L,
    H = L A^T (D M^-1 D^T)^-1 A L, J = diag(m_i l_i^2 / 3); the ground law gives f and tau.
    """

    def __init__(self, params: SnakeParameters, ground=ViscousGround):
        self.params = params
        self.ground = ground(params)                # ground contact law (ground.py)
        self._holds = bool(getattr(self.ground, "stiction", False))    # stiction.py
        n = self.n = params.n
        self.D = difference_matrix(n)
        self.A = addition_matrix(n)
        Minv = np.diag(1.0 / params.m)
        L = np.diag(params.l)
        with np.errstate(all="ignore"):          # checked below, named in the error
            W = np.linalg.inv(self.D @ Minv @ self.D.T)
            self.N = Minv @ self.D.T @ W @ self.A @ L
            self.H = L @ self.A.T @ W @ self.A @ L
        if not (np.isfinite(self.N).all() and np.isfinite(self.H).all()):
            raise ModelInputError(f"m={params.m.tolist()!r}, l={params.l.tolist()!r} are invalid: "
                                  "the constant matrices N, H of eq. (6) are not finite")
        self.H = 0.5 * (self.H + self.H.T)  # symmetric by construction; remove round-off
        self.N_T = np.ascontiguousarray(self.N.T)
        self.J = params.m * params.l ** 2 / 3.0
        self.mass = float(params.m.sum())
        self._J_diag = np.diag(self.J)
        # slices of the state vector
        self.i_theta = slice(0, n)
        self.i_theta_dot = slice(n, 2 * n)
        self.i_w = slice(2 * n, 2 * n + 2)
        self.i_w_dot = slice(2 * n + 2, 2 * n + 4)
        self.state_size = 2 * n + 4

    # ----------------------------------------------------------------- state helpers
    def initial_state(self, theta=None, theta_dot=None, w=(0.0, 0.0), w_dot=(0.0, 0.0)):
        """State vector; default: straight along +x (theta = 0), at rest, CoM at the origin."""
        n = self.n
        q = np.zeros(self.state_size)
        q[self.i_theta] = 0.0 if theta is None else theta
        q[self.i_theta_dot] = 0.0 if theta_dot is None else theta_dot
        q[self.i_w] = w
        q[self.i_w_dot] = w_dot
        if q.size != 2 * n + 4:
            raise ModelInputError("state has the wrong size")
        return q

    def split(self, q):
        """(theta, theta_dot, w, w_dot) views of a state vector."""
        return q[self.i_theta], q[self.i_theta_dot], q[self.i_w], q[self.i_w_dot]

    def state_names(self) -> list[str]:
        """Names of the state vector's entries (1-based link indices, as in the FMU)."""
        links = range(1, self.n + 1)
        return ([f"theta[{i}]" for i in links] + [f"theta_dot[{i}]" for i in links]
                + ["w_x", "w_y", "w_x_dot", "w_y_dot"])

    # ----------------------------------------------------------------- kinematics
    def link_positions(self, theta, w):
        """Link centres: x = e w_x - N cos(theta), y = e w_y - N sin(theta)."""
        return w[0] - self.N @ np.cos(theta), w[1] - self.N @ np.sin(theta)

    def link_velocities(self, theta, theta_dot, w_dot):
        """z_dot = Fcal theta_dot + E w_dot, Fcal = [N S_theta; -N C_theta]."""
        return (w_dot[0] + self.N @ (np.sin(theta) * theta_dot),
                w_dot[1] - self.N @ (np.cos(theta) * theta_dot))

    def mass_matrix(self, theta):
        """F(theta) = J + S H S + C H C, i.e. F_ij = J_i delta_ij + H_ij cos(theta_i - theta_j)."""
        s, c = np.sin(theta), np.cos(theta)
        return self._J_diag + self.H * (np.outer(s, s) + np.outer(c, c))

    def coriolis_matrix(self, theta):
        """C(theta) = S H C - C H S, i.e. C_ij = H_ij sin(theta_i - theta_j)."""
        s, c = np.sin(theta), np.cos(theta)
        return self.H * (np.outer(s, c) - np.outer(c, s))

    # ----------------------------------------------------------------- dynamics
    def _accelerations(self, theta, theta_dot, w_dot, u, w=(0.0, 0.0)):
        """Solve eq. (6) at torques u (n-1): returns theta_ddot and the ground forces f as
        complex numbers f_x + i f_y (m w_ddot = E^T f = sum f, eq. 5).

        F theta_ddot + C theta_dot^2 = D^T u + tau + Fcal^T f   (eq. 4)

        f and tau come from the ground law (``self.ground``, see ground.py); the paper's is
        the anisotropic viscous law of eq. (1)-(3).

        The plane is written as complex numbers (z = x + i y, e = exp(i theta) = cos + i sin),
        which turns the paper's paired S_theta/C_theta products into single operations; this is
        the hot path (4 calls per RK4 step), so fewer numpy calls matter:

        * z_dot = w_dot - i N (e theta_dot)                  (z_dot = Fcal theta_dot + E w_dot)
        * conj(e) z_dot = v_t + i v_n, the velocity of each link centre in its own frame
        * Fcal^T f - C theta_dot^2 = -Im(conj(e) (N^T f - H (e theta_dot^2)))
          (S N^T f_x - C N^T f_y and S H C td^2 - C H S td^2 of eq. 4)
        * F_ij = J_i delta_ij + H_ij Re(e_i conj(e_j)).

        tests/plant_fmu/test_model.py checks this against the real matrix forms, a per-link
        quadrature of the friction and an independent Newton-Euler solution.
        """
        e = np.exp(1j * theta)
        ec = e.conj()
        z_dot = complex(w_dot[0], w_dot[1]) - 1j * (self.N @ (e * theta_dot))
        v = ec * z_dot                                  # v_t + i v_n in each link's frame
        z = (complex(w[0], w[1]) - self.N @ e) if self.ground.uses_positions else None
        f, tau = self.ground.forces(e, v, theta_dot, z)  # eq. (1)-(3) for the viscous ground
        X = self.N_T @ f - self.H @ (e * (theta_dot * theta_dot))
        g = -(ec * X).imag
        g += tau
        g[:-1] += u                                     # D^T u
        g[1:] -= u
        F = self.H * (e[:, None] * ec).real             # F = J + S H S + C H C
        F += self._J_diag
        theta_ddot = _solve(F, g)
        if self._holds:
            return self._hold(e, theta_dot, v, z, F, theta_ddot, f)
        return theta_ddot, f

    def _hold(self, e, theta_dot, v, z, F, theta_ddot, f):
        """(theta_ddot, f) with the forces that hold the friction components in the stick band
        (stiction.py: Karnopp's model through the Delassus matrix W = Q F^-1 Q^T + R R^T / m):
        the minimiser of 1/2 lambda^T W lambda + b^T lambda over |lambda| <= the breakaway
        forces, b the slip accelerations without them plus v / stick_time."""
        limit = self.ground.stick_limits(v, z)
        held = np.flatnonzero(limit > 0.0)
        if not held.size:
            return theta_ddot, f
        link = held % self.n
        d = np.where(held < self.n, e[link], 1j * e[link])      # the components' directions
        response, W = self._delassus(e, link, d, F)
        b = (self._free_slip_rates(e, theta_dot, v, theta_ddot, f)[held]
             + np.concatenate([v.real, v.imag])[held] / self.ground.stick_time)
        W[np.diag_indices_from(W)] += EPSILON * float(np.max(np.diag(W)))
        force = solve_box_qp(W, b, limit[held])
        f = f.copy()
        np.add.at(f, link, d * force)
        return theta_ddot + response @ force, f

    def _delassus(self, e, link, d, F):
        """(F^-1 Q^T, W) of the components acting along d (complex directions) at the links
        ``link``. A unit force there gives the generalised force -Im(conj(e) N^T f) of eq. (4)
        (a column of Q^T), the angular accelerations F^-1 Q^T, the centre of mass's d / m (eq.
        5), so the link accelerations z_ddot = w_ddot - i N (e theta_ddot); W's row j is that
        acceleration along component j, Re(conj(d_j) z_ddot_j), symmetrised (round-off)."""
        B = -(e.conj()[:, None] * (self.N[link, :].T * d[None, :])).imag      # Q^T, (n, m)
        response = np.linalg.solve(F, B)
        Z = d[None, :] / self.mass - 1j * (self.N @ (e[:, None] * response))
        W = (d.conj()[:, None] * Z[link, :]).real
        return response, 0.5 * (W + W.T)

    def _free_slip_rates(self, e, theta_dot, v, theta_ddot, f):
        """The slip accelerations v_dot = conj(e) z_ddot - i theta_dot v of every component
        (tangential of links 1..n, then normal) at the accelerations without the holding
        forces, z_ddot = w_ddot + N (e theta_dot^2) - i N (e theta_ddot), w_ddot = sum f / m."""
        z_ddot = (f.sum() / self.mass + self.N @ (e * (theta_dot * theta_dot))
                  - 1j * (self.N @ (e * theta_ddot)))
        slip = e.conj() * z_ddot - 1j * theta_dot * v
        return np.concatenate([slip.real, slip.imag])

    def ground_forces(self, q, u):
        """(f, tau) of the ground on every link at (q, u), the holding forces of stiction
        included (they depend on u): the loads of eq. (4)-(5)."""
        theta, theta_dot, w, w_dot = self.split(q)
        e = np.exp(1j * theta)
        z_dot = complex(w_dot[0], w_dot[1]) - 1j * (self.N @ (e * theta_dot))
        z = (complex(w[0], w[1]) - self.N @ e) if self.ground.uses_positions else None
        _, tau = self.ground.forces(e, e.conj() * z_dot, theta_dot, z)
        return self._accelerations(theta, theta_dot, w_dot, u, w)[1], tau

    def accelerations(self, theta, theta_dot, w_dot, u, w=(0.0, 0.0)):
        """(theta_ddot, w_ddot) of eq. (6) (``w``: the centre of mass, for position-dependent
        ground); see :meth:`_accelerations`."""
        theta_ddot, f = self._accelerations(theta, theta_dot, w_dot, u, w)
        total = f.sum() / self.mass
        return theta_ddot, np.array((total.real, total.imag))

    def rhs(self, q, u):
        """Time derivative of the state q = [theta, theta_dot, w, w_dot] at torques u."""
        n = self.n
        out = np.empty(self.state_size)
        theta_dot = q[n:2 * n]
        out[:n] = theta_dot
        out[2 * n:2 * n + 2] = q[2 * n + 2:]
        out[n:2 * n], f = self._accelerations(q[:n], theta_dot, q[2 * n + 2:], u, q[2 * n:2 * n + 2])
        w_ddot = f.sum() / self.mass                  # m w_ddot = E^T f  (eq. 5)
        out[2 * n + 2] = w_ddot.real
        out[2 * n + 3] = w_ddot.imag
        return out

    # ----------------------------------------------------------------- integration
    def step(self, q, u, h, substeps=1):
        """Advance q by h with ``substeps`` classical RK4 steps, u held constant (zero-order hold).

        RK4's global error is O((h/substeps)^4); the input is constant over the step, so the
        right-hand side is smooth and the order is attained. Returns the new state.
        """
        dt = h / substeps
        f = self.rhs
        for _ in range(substeps):
            k1 = f(q, u)
            k2 = f(q + 0.5 * dt * k1, u)
            k3 = f(q + 0.5 * dt * k2, u)
            k4 = f(q + dt * k3, u)
            q = q + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return q

    def step_adaptive(self, q, u, h, rtol, atol, max_step, control, max_steps=None):
        """Advance q by h with the Dormand-Prince RK5(4)7M pair under error control, u held:
        (the new state, status 1 ok / 0 not finite / -1 the step limit or a vanishing step).

        Dormand and Prince, J. Comput. Appl. Math. 6 (1980); tableau of Hairer, Norsett and
        Wanner, Solving ODEs I, Table II.5.2; error norm and step control HNW I eq.
        (II.4.11)-(II.4.13): err = sqrt(mean((e_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)),
        h_new = h min(5, max(0.2, 0.9 err^-1/5)), accepted where err <= 1; the 5th-order
        solution is kept (local extrapolation), FSAL. ``control`` = [step proposal (0: start at
        min(max_step, h)), steps taken, steps rejected], updated in place; the last step is cut
        to land on h, and an accepted cut step does not shrink the proposal. kernel.c's
        snake_step_adaptive is the same algorithm, operation for operation."""
        max_steps = MAX_ADAPTIVE_STEPS if max_steps is None else max_steps
        f, size = self.rhs, self.state_size
        y = np.array(q, dtype=float)
        t = 0.0
        step = min(control[0], max_step) if control[0] > 0.0 else min(max_step, h)
        k = [None] * 7
        count = 0
        while t < h:
            if count >= max_steps or not step > 1e-12 * h:
                return y, -1
            count += 1
            last = t + step >= h
            hs = h - t if last else step
            if k[0] is None:
                k[0] = f(y, u)
            for j in range(1, 7):
                acc = np.zeros(size)
                for m in range(j):
                    acc += DP_A[j][m] * k[m]
                stage = y + hs * acc
                if j == 6:
                    y_new = stage
                k[j] = f(stage, u)
            e = np.zeros(size)
            for m in range(7):
                e += DP_E[m] * k[m]
            r = hs * e / (atol + rtol * np.maximum(np.abs(y), np.abs(y_new)))
            total = 0.0
            for x in (r * r).tolist():             # in order, as kernel.c sums
                total += x
            err = math.sqrt(total / size) if math.isfinite(total) else math.inf
            if err <= 1.0:
                t = h if last else t + hs
                y = y_new
                k[0] = k[6]                         # FSAL
                control[1] += 1.0
                grown = hs * min(5.0, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else hs * 5.0
                step = min(max_step, max(step, grown) if last and hs < step else grown)
            else:
                control[2] += 1.0
                step = hs * (max(0.2, 0.9 * err ** -0.2) if math.isfinite(err) else 0.2)
        control[0] = step
        return y, int(bool(np.all(np.isfinite(y))))

    # ----------------------------------------------------------------- outputs
    def contact_state(self, q):
        """(total peg contact force on the snake as f_x + i f_y, number of active contacts)."""
        f, _, count, _ = self.contact_links(q)
        return complex(f.sum()), count

    def contact_links(self, q):
        """The pegs' force on each link centre (f_x + i f_y), the links' directions e, the
        number of active contacts and, per link, where along it they act (GroundContact.contacts
        with ``where``; zeros without pegs)."""
        theta, theta_dot, w, w_dot = self.split(q)
        e = np.exp(1j * theta)
        contacts = getattr(self.ground, "contacts", None)
        if contacts is None or not len(self.ground.pegs):
            return np.zeros(self.n, dtype=complex), e, 0, np.zeros(self.n)
        z = complex(w[0], w[1]) - self.N @ e
        z_dot = complex(w_dot[0], w_dot[1]) - 1j * (self.N @ (e * theta_dot))
        f, _, count, position = contacts(e, z_dot, theta_dot, z, where=True)
        return f, e, count, position

    def kinetic_energy(self, q):
        """T = 1/2 theta_dot^T F theta_dot + 1/2 m |w_dot|^2."""
        theta, theta_dot, _, w_dot = self.split(q)
        return 0.5 * theta_dot @ self.mass_matrix(theta) @ theta_dot + 0.5 * self.mass * (w_dot @ w_dot)


class OutputMap:
    """The plant's outputs as functions of the state q and the torques u, written into one
    array laid out by ``layout`` (output name -> slice; the FMU's variable table gives it).

    * linear in q, one matrix product: theta, theta_dot, phi = D theta, phi_dot = D theta_dot,
      xi = (1/n) sum theta_i (the heading), w_x, w_y, w_x_dot, w_y_dot;
    * v = w_x_dot cos(xi) + w_y_dot sin(xi) (the forward speed);
    * link centres x = e w_x - N cos(theta), y = e w_y - N sin(theta);
    * power = u . phi_dot, the motors' mechanical power (depends on u: :meth:`fill_power`);
    * contact_force_x, contact_force_y, contact_count: the pegs' total force on the snake and
      the number of active link-peg contacts (zero on the paper's ground);
    * contact_force_t, contact_force_n, contact_position (per link): the contact sensing, the
      pegs' force on each link in its frame and where on its axis it acts (:meth:`_sense`).
    """

    LINEAR = ("theta", "theta_dot", "phi", "phi_dot", "xi", "w_x", "w_y", "w_x_dot", "w_y_dot")
    NAMES = LINEAR + ("v", "x", "y", "power")
    CONTACT = ("contact_force_x", "contact_force_y", "contact_count")
    SENSING = ("contact_force_t", "contact_force_n", "contact_position")

    def __init__(self, model: SnakeModel, layout: dict):
        missing = set(self.NAMES) - set(layout)
        if missing:
            raise ModelInputError(f"output layout lacks {', '.join(sorted(missing))}")
        n = self.n = model.n
        self.N = model.N
        D = difference_matrix(n)
        blocks = {"theta": (model.i_theta, np.eye(n)), "theta_dot": (model.i_theta_dot, np.eye(n)),
                  "phi": (model.i_theta, D), "phi_dot": (model.i_theta_dot, D),
                  "xi": (model.i_theta, np.full((1, n), 1.0 / n)),
                  "w_x": (slice(2 * n, 2 * n + 1), np.eye(1)),
                  "w_y": (slice(2 * n + 1, 2 * n + 2), np.eye(1)),
                  "w_x_dot": (slice(2 * n + 2, 2 * n + 3), np.eye(1)),
                  "w_y_dot": (slice(2 * n + 3, 2 * n + 4), np.eye(1))}
        rows, mats = [], []
        for key in self.LINEAR:
            cols, block = blocks[key]
            m = np.zeros((block.shape[0], model.state_size))
            m[:, cols] = block
            rows.extend(range(layout[key].start, layout[key].stop))
            mats.append(m)
        self._rows = np.array(rows)
        self._matrix = np.vstack(mats)
        self._xi = layout["xi"].start
        self._v = layout["v"].start
        self._x, self._y = layout["x"], layout["y"]
        self._phi_dot = layout["phi_dot"]
        self._power = layout["power"].start
        self._model = model
        self._contact = [layout[k].start for k in self.CONTACT] if self.CONTACT[0] in layout else None
        self._sensing = tuple(layout[k] for k in self.SENSING) if self.SENSING[0] in layout else None
        self._pegs = len(getattr(model.ground, "pegs", ())) > 0    # else the contact outputs are 0

    def fill(self, y, q, u) -> float:
        """Every output at (q, u) into ``y``; returns the power (see :meth:`fill_power`)."""
        n = self.n
        y[self._rows] = self._matrix @ q
        xi = y[self._xi]
        y[self._v] = q[2 * n + 2] * math.cos(xi) + q[2 * n + 3] * math.sin(xi)
        theta = q[:n]
        y[self._x] = q[2 * n] - self.N @ np.cos(theta)
        y[self._y] = q[2 * n + 1] - self.N @ np.sin(theta)
        if self._contact is not None:
            force, count = self._model.contact_state(q) if self._pegs else (0j, 0)
            y[self._contact] = force.real, force.imag, count
        if self._sensing is not None and self._pegs:
            self._sense(y, q)
        return self.fill_power(y, u)

    def _sense(self, y, q) -> None:
        """contact_force_t + i contact_force_n = conj(e) f per link (the link's frame), and
        contact_position: the link's contact points along it, weighted by the forces' magnitudes."""
        f, e, _, where = self._model.contact_links(q)
        local = e.conj() * f
        t, n, position = self._sensing
        y[t], y[n], y[position] = local.real + 0.0, local.imag + 0.0, where     # + 0.0: no -0

    def fill_power(self, y, u) -> float:
        """power = u . phi_dot into ``y`` (after u changed); returned (may be inf on overflow)."""
        with np.errstate(all="ignore"):
            power = float(u @ y[self._phi_dot])
        y[self._power] = power
        return power
