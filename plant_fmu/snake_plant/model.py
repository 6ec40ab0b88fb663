"""Planar n-link snake robot on a plane with anisotropic viscous friction.

Pure numpy: no FMI here. This is the model of Saito, Fukaya and Iwasaki (IEEE CSM 2002) as
restated in ``shared/spec/model.md``; equation numbers are those of the source paper.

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

from dataclasses import dataclass

import numpy as np

MIN_LINKS = 2
MAX_LINKS = 64

try:  # numpy's solve gufunc without the Python-level checks of np.linalg.solve (4x faster
    # for 6x6); F is symmetric positive definite, so the checks buy nothing here.
    from numpy.linalg._umath_linalg import solve1 as _solve
except ImportError:  # pragma: no cover - other numpy layouts
    _solve = np.linalg.solve


class ModelInputError(ValueError):
    """A model parameter or input is outside its physical domain (message names it)."""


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

    @classmethod
    def uniform(cls, n: int, m=1.0, l=1.0, c_t=0.1, c_n=10.0) -> "SnakeParameters":
        """The paper's snake (defaults m_i = 1 kg, l_i = 1 m, c_t = 0.1, c_n = 10)."""
        n = check_link_count(n)
        full = lambda value: np.full(n, float(value))  # noqa: E731
        return cls(full(m), full(l), full(c_t), full(c_n))

    def __post_init__(self):
        arrays = {}
        for name in ("m", "l", "c_t", "c_n"):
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

    @property
    def n(self) -> int:
        return self.m.size


class SnakeModel:
    """Equations of motion (4)-(6) of the snake, with constant matrices built once.

    Constant (eq. 6 notation): N = M^-1 D^T (D M^-1 D^T)^-1 A L,
    H = L A^T (D M^-1 D^T)^-1 A L, J = diag(m_i l_i^2 / 3), D_tau = C_n J.
    """

    def __init__(self, params: SnakeParameters):
        self.params = params
        n = self.n = params.n
        self.D = difference_matrix(n)
        self.A = addition_matrix(n)
        Minv = np.diag(1.0 / params.m)
        L = np.diag(params.l)
        W = np.linalg.inv(self.D @ Minv @ self.D.T)
        self.N = Minv @ self.D.T @ W @ self.A @ L
        self.H = L @ self.A.T @ W @ self.A @ L
        self.H = 0.5 * (self.H + self.H.T)  # symmetric by construction; remove round-off
        self.N_T = np.ascontiguousarray(self.N.T)
        self.J = params.m * params.l ** 2 / 3.0
        self.D_tau = params.c_n * self.J            # eq. (2)-(3): tau = -D_tau theta_dot
        self.mass = float(params.m.sum())
        self.ct_m = params.c_t * params.m           # diagonal of C_t M (eq. 3)
        self.cn_m = params.c_n * params.m           # diagonal of C_n M (eq. 3)
        self._J_diag = np.diag(self.J)
        self._neg_ct_m = -self.ct_m
        self._neg_cn_m = -self.cn_m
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

    def friction_forces(self, theta, xd, yd):
        """Eq. (1)/(3): per-link force f = -Omega D_f Omega^T z_dot, returned as (f_x, f_y)."""
        s, c = np.sin(theta), np.cos(theta)
        f_t = -self.ct_m * (c * xd + s * yd)      # tangential component
        f_n = -self.cn_m * (-s * xd + c * yd)     # normal component
        return c * f_t - s * f_n, s * f_t + c * f_n

    # ----------------------------------------------------------------- dynamics
    def _accelerations(self, theta, theta_dot, w_dot, u):
        """Solve eq. (6) at torques u (n-1): returns theta_ddot and the friction forces f as
        complex numbers f_x + i f_y (m w_ddot = E^T f = sum f, eq. 5).

        F theta_ddot + C theta_dot^2 = D^T u + tau + Fcal^T f   (eq. 4)

        The plane is written as complex numbers (z = x + i y, e = exp(i theta) = cos + i sin),
        which turns the paper's paired S_theta/C_theta products into single operations; this is
        the hot path (4 calls per RK4 step), so fewer numpy calls matter:

        * z_dot = w_dot - i N (e theta_dot)                  (z_dot = Fcal theta_dot + E w_dot)
        * conj(e) z_dot = v_t + i v_n; f = -e (C_t M v_t + i C_n M v_n)      (eq. 1, Omega D_f Omega^T)
        * Fcal^T f - C theta_dot^2 = -Im(conj(e) (N^T f - H (e theta_dot^2)))
          (S N^T f_x - C N^T f_y and S H C td^2 - C H S td^2 of eq. 4)
        * tau = -D_tau theta_dot (eq. 2); F_ij = J_i delta_ij + H_ij Re(e_i conj(e_j)).

        tests/plant_fmu/test_model.py checks this against the real matrix forms, a per-link
        quadrature of the friction and an independent Newton-Euler solution.
        """
        e = np.exp(1j * theta)
        ec = e.conj()
        z_dot = complex(w_dot[0], w_dot[1]) - 1j * (self.N @ (e * theta_dot))
        v = ec * z_dot                                  # v_t + i v_n in each link's frame
        f = e * (self._neg_ct_m * v.real + 1j * (self._neg_cn_m * v.imag))
        X = self.N_T @ f - self.H @ (e * (theta_dot * theta_dot))
        g = -(ec * X).imag
        g -= self.D_tau * theta_dot                     # eq. (2)
        g[:-1] += u                                     # D^T u
        g[1:] -= u
        F = self.H * (e[:, None] * ec).real             # F = J + S H S + C H C
        F += self._J_diag
        return _solve(F, g), f

    def accelerations(self, theta, theta_dot, w_dot, u):
        """(theta_ddot, w_ddot) of eq. (6); see :meth:`_accelerations`."""
        theta_ddot, f = self._accelerations(theta, theta_dot, w_dot, u)
        total = f.sum() / self.mass
        return theta_ddot, np.array((total.real, total.imag))

    def rhs(self, q, u):
        """Time derivative of the state q = [theta, theta_dot, w, w_dot] at torques u."""
        n = self.n
        out = np.empty(self.state_size)
        theta_dot = q[n:2 * n]
        out[:n] = theta_dot
        out[2 * n:2 * n + 2] = q[2 * n + 2:]
        out[n:2 * n], f = self._accelerations(q[:n], theta_dot, q[2 * n + 2:], u)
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

    # ----------------------------------------------------------------- outputs
    def kinetic_energy(self, q):
        """T = 1/2 theta_dot^T F theta_dot + 1/2 m |w_dot|^2."""
        theta, theta_dot, _, w_dot = self.split(q)
        return 0.5 * theta_dot @ self.mass_matrix(theta) @ theta_dot + 0.5 * self.mass * (w_dot @ w_dot)

    @staticmethod
    def heading(theta):
        """xi = (1/n) sum theta_i."""
        return float(np.mean(theta))

    @staticmethod
    def forward_speed(theta, w_dot):
        """v = w_x_dot cos(xi) + w_y_dot sin(xi)."""
        xi = np.mean(theta)
        return float(w_dot[0] * np.cos(xi) + w_dot[1] * np.sin(xi))
