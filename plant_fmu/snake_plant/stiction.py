"""Stiction of the stick-slip ground laws: the forces that hold the links in the stick band.

Karnopp's model (D. Karnopp, "Computer simulation of stick-slip friction in mechanical dynamic
systems", ASME J. Dyn. Syst. Meas. Control 107, 1985, 100-103): where a contact's slip is in
the band |v| < v_stick, the friction is whatever force keeps it from slipping, up to the
breakaway force L = mu_s m g; beyond the band it is the kinetic law. A snake's links are
chained by its joints, so the holding force of one link depends on what its neighbours are
held with: the forces lambda of all the components k in the band (tangential or normal, at a
link centre) are found at once, from the accelerations of eq. (4)-(5).

The slip accelerations are affine in lambda, v_dot_S = b + W lambda, with the Delassus matrix

    W = Q F^-1 Q^T + R R^T / m_total       (symmetric, positive semi-definite)

where Q^T lambda is the generalised force of eq. (4), -Im(conj(e) N^T f) with f = e lambda at
the links, and R the components' directions (the centre of mass, eq. 5). Each component in
the band is held so that its residual slip decays, v_dot_k = -v_k / stick_time (it enters the
band with |v_k| < v_stick; without the decay it would creep at that speed): with
b <- b + v / stick_time, the holding forces are the solution of the box-constrained linear
complementarity problem

    r = W lambda + b,   -L <= lambda <= L,   r_k = 0 where |lambda_k| < L_k,
    r_k <= 0 where lambda_k = L_k,   r_k >= 0 where lambda_k = -L_k,

i.e. the minimiser of 1/2 lambda^T W lambda + b^T lambda over the box (the box-constrained or
mixed LCP: Cottle, Pang and Stone, *The Linear Complementarity Problem*, 1992, ch. 1). A
component at its bound breaks away: it is held with the breakaway force and slips. W is
singular when more components are in the band than the snake has degrees of freedom (n + 2; a
resting snake has 2n): the forces are
then statically indeterminate and the accelerations are not, so W gets a regularisation
EPSILON max(W_kk) on its diagonal (its residual acceleration, EPSILON times the force, is a
creep below 1e-9 m/s here), which picks one set of forces.

:func:`solve_box_qp` is the primal active-set method of Nocedal and Wright, *Numerical
Optimization*, 2nd ed. (Springer 2006), Algorithm 16.3, for bounds; kernel.c's solve_box_qp
is the same algorithm in C.
"""
from __future__ import annotations

import numpy as np

#: the regularisation of the Delassus matrix, relative to its largest diagonal entry
EPSILON = 1e-9
#: the multipliers' tolerance, relative to the problem's scale (max |b|, max W_kk L_k)
TOLERANCE = 1e-12
#: the active-set iterations allowed for m components: ITERATIONS_PER_COMPONENT m + EXTRA_ITERATIONS
ITERATIONS_PER_COMPONENT, EXTRA_ITERATIONS = 4, 20


def max_iterations(m: int) -> int:
    """The active-set iterations allowed for m components (each adds or drops one bound; past
    it the last iterate, feasible, is kept)."""
    return ITERATIONS_PER_COMPONENT * m + EXTRA_ITERATIONS


def c_constants() -> str:
    """These constants as C #defines (HOLD_*), for kernel.c's generated kernel_layout.h: the C
    solver uses the very numbers."""
    values = {"EPSILON": EPSILON, "TOLERANCE": TOLERANCE,
              "ITERATIONS_PER_COMPONENT": ITERATIONS_PER_COMPONENT, "EXTRA_ITERATIONS": EXTRA_ITERATIONS}
    return "".join(f"#define HOLD_{name} {value!r}\n" for name, value in values.items())   # cgen.defines


def solve_box_qp(A, b, limit) -> np.ndarray:
    """The minimiser of 1/2 x^T A x + b^T x over -limit <= x <= limit (A symmetric positive
    definite): Nocedal and Wright, Algorithm 16.3, from x = 0 with no bound active.

    Each iteration solves A_FF x_F = -(b_F + A_FB x_B) on the free set F; if that point leaves
    the box, x moves towards it up to the first bound met (which becomes active), else x
    takes it and the bound whose multiplier -side_k r_k (r = A x + b) is most negative is
    released; none below -TOLERANCE scale: x is optimal."""
    m = len(b)
    x = np.zeros(m)
    side = np.zeros(m)                       # 0 free, +1 at the upper bound, -1 at the lower
    scale = max(float(np.max(np.abs(b))), float(np.max(np.diag(A) * limit)))
    tolerance = TOLERANCE * scale
    for _ in range(max_iterations(m)):
        free = np.flatnonzero(side == 0.0)
        held = np.flatnonzero(side != 0.0)
        target = x.copy()
        if free.size:
            rhs = -(b[free] + A[np.ix_(free, held)] @ x[held])
            target[free] = np.linalg.solve(A[np.ix_(free, free)], rhs)
        alpha, block, block_side = 1.0, -1, 0.0
        for k in free.tolist():
            for bound in (1.0, -1.0):
                if bound * target[k] > limit[k]:        # the step leaves the box through k
                    t = (bound * limit[k] - x[k]) / (target[k] - x[k])
                    if t < alpha:
                        alpha, block, block_side = t, k, bound
        x[free] += alpha * (target[free] - x[free])
        if block >= 0:
            x[block] = block_side * limit[block]
            side[block] = block_side
            continue
        if not held.size:
            return x
        multipliers = -side[held] * (A[held] @ x + b[held])
        worst = int(np.argmin(multipliers))
        if not multipliers[worst] < -tolerance:
            return x
        side[held[worst]] = 0.0
    return x
