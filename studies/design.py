"""Controller analysis and design with python-control, checked on the co-simulation.

1. **Linear model.** Around the straight posture at rest (theta = 0, theta_dot = 0, w_dot = 0)
   every term of eq. (6) that is not linear in the velocities vanishes (C theta_dot^2 is
   quadratic; the friction rotation Omega(theta) multiplies velocities), so the linearisation is
   F0 theta_ddot = -(D_tau + N^T C_n M N) theta_dot + N^T C_n M e w_y_dot + D^T u,
   m w_x_ddot = -sum(c_t m) w_x_dot / ..., with F0 = J + H (see :func:`linearize_straight`).
   The shape dynamics (eq. 8) u -> phi = D theta follow; tests compare them with central finite
   differences of the nonlinear model and with nonlinear runs for small motions.
2. **Inner loop C_phi** (PD on e = phi* - phi with e_dot = phi_dot* - phi_dot): per-joint loop
   L_i = C G_ii with the sampling modelled as a delay of h/2 (zero-order hold; Pade, order 2):
   gain/phase margins, closed-loop bandwidth, and the tracking of the travelling serpenoid wave
   phi*_i = alpha sin(omega t + (i-1) beta) at the gait frequency through the full MIMO closed
   loop (amplitude ratio and phase lag per joint).
3. **Inner-loop design**: minimise the tracking error at omega0 over (Kp, Kd) with phase margin
   >= 45 deg on every joint and a torque bound (scipy.optimize on the linear model).
4. **Outer loops**: identify omega -> v (static gain, first-order lag) and gamma -> xi_dot
   (static gain) from open-loop co-simulation runs (gait-cycle averages), then place the poles
   of PI speed and PD heading loops for stated specs; verify on the co-simulation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from controller_fmu.snake_controller.controller import ControllerSettings
from plant_fmu.snake_plant import SnakeModel, SnakeParameters
from ssp.build import DEFAULT_LINKS

_PAPER = ControllerSettings()
PAPER_GAINS = {k: getattr(_PAPER, k) for k in ("Kp_phi", "Kd_phi", "Kp_v", "Kd_v", "Kp_xi", "Kd_xi")}


# ----------------------------------------------------------------------------- linear model
def linearize_straight(params: SnakeParameters):
    """(A, B) of x_dot = A x + B u at the straight posture at rest, state
    x = [theta, theta_dot, w, w_dot] (2n + 4), input u (n - 1). See the module docstring."""
    model = SnakeModel(params)
    n, p = model.n, params
    F0 = np.diag(model.J) + model.H
    CnM = np.diag(p.c_n * p.m)
    e = np.ones(n)
    damping = np.diag(model.ground.D_tau) + model.N.T @ CnM @ model.N
    coupling = model.N.T @ CnM @ e                      # theta_ddot from w_y_dot
    F0inv = np.linalg.inv(F0)
    A = np.zeros((2 * n + 4, 2 * n + 4))
    B = np.zeros((2 * n + 4, n - 1))
    A[:n, n:2 * n] = np.eye(n)
    A[2 * n:2 * n + 2, 2 * n + 2:] = np.eye(2)
    A[n:2 * n, n:2 * n] = -F0inv @ damping
    A[n:2 * n, 2 * n + 3] = F0inv @ coupling
    B[n:2 * n, :] = F0inv @ model.D.T
    A[2 * n + 2, 2 * n + 2] = -np.sum(p.c_t * p.m) / model.mass              # w_x_ddot
    A[2 * n + 3, 2 * n + 3] = -np.sum(p.c_n * p.m) / model.mass              # w_y_ddot
    A[2 * n + 3, n:2 * n] = (e @ CnM @ model.N) / model.mass                 # y_dot = e w_y_dot - N theta_dot
    return A, B


def linearize_numerically(params: SnakeParameters, q0=None, u0=None, eps=1e-6):
    """(A, B) by central differences of the nonlinear right-hand side. (Not ``ct.linearize``:
    it would need the model wrapped as a NonlinearIOSystem and takes one-sided differences;
    this independent check wants central ones, error O(eps^2).)"""
    model = SnakeModel(params)
    q0 = model.initial_state() if q0 is None else np.asarray(q0, float)
    u0 = np.zeros(model.n - 1) if u0 is None else np.asarray(u0, float)
    A = np.zeros((q0.size, q0.size))
    B = np.zeros((q0.size, u0.size))
    for k in range(q0.size):
        d = np.zeros(q0.size)
        d[k] = eps
        A[:, k] = (model.rhs(q0 + d, u0) - model.rhs(q0 - d, u0)) / (2 * eps)
    for k in range(u0.size):
        d = np.zeros(u0.size)
        d[k] = eps
        B[:, k] = (model.rhs(q0, u0 + d) - model.rhs(q0, u0 - d)) / (2 * eps)
    return A, B


def shape_plant(params: SnakeParameters):
    """MIMO state-space u -> phi (n-1 x n-1) of the linearised snake."""
    A, B = linearize_straight(params)
    n = params.n
    model = SnakeModel(params)
    C = np.zeros((n - 1, 2 * n + 4))
    C[:, :n] = model.D
    return ct.ss(A, B, C, np.zeros((n - 1, n - 1)))


def joint_transfer_function(plant, i):
    """SISO transfer function u_i -> phi_i (1-based i), minimal realisation."""
    return ct.minreal(ct.ss2tf(plant[i - 1, i - 1]), verbose=False)


# ----------------------------------------------------------------------------- inner loop
def sampled_shape_plant(params: SnakeParameters, h: float):
    """The linearised snake sampled with a zero-order hold at the communication step h, outputs
    [phi; phi_dot] (what the controller FMU receives): exact for the co-simulation's sampling."""
    A, B = linearize_straight(params)
    model = SnakeModel(params)
    n, k = params.n, params.n - 1
    C = np.zeros((2 * k, 2 * n + 4))
    C[:k, :n] = model.D
    C[k:, n:2 * n] = model.D
    return ct.sample_system(ct.ss(A, B, C, np.zeros((2 * k, k))), h, method="zoh")


def margins(loop):
    """(gain margin, phase margin [deg], phase-crossover w, gain-crossover w) of a SISO loop."""
    gm, pm, wcg, wcp = ct.margin(loop)
    return float(gm), float(pm), float(wcg), float(wcp)


def sampling_delay(h, order=2):
    """Zero-order hold as a delay of h/2 (Pade approximation), for continuous-time margins."""
    num, den = ct.pade(h / 2.0, order)
    return ct.tf(num, den)


@dataclass
class InnerLoop:
    Kp: float
    Kd: float
    gm: list                 # per joint, continuous loop Kp G_ii + Kd s G_ii with the h/2 delay
    pm: list                 # [deg]
    wcp: list                # gain crossover [rad/s]
    bandwidth: list          # -3 dB of the per-joint closed loop [rad/s]
    shape_radius: float      # spectral radius of the sampled MIMO closed loop, shape modes
    mimo_gain_margin: float  # largest factor on both gains keeping the sampled loop stable
    amplitude_ratio: list    # |phi_i| / |phi*_i| at the gait frequency (sampled MIMO loop)
    phase_lag_deg: list
    tracking_error: float    # |r - phi| / |r| of the complex amplitudes


class _Sampled:
    """The sampled loop's matrices, built once per (params, h)."""

    def __init__(self, params, h):
        self.sysd = sampled_shape_plant(params, h)
        self.k = params.n - 1
        self.h = h
        # rigid-body modes (x, y, overall rotation) stay at z = 1 whatever the gains
        self.rigid = int(np.sum(np.abs(np.linalg.eigvals(self.sysd.A) - 1.0) < 1e-9))

    def radius(self, Kp, Kd):
        K = np.hstack([Kp * np.eye(self.k), Kd * np.eye(self.k)])
        ev = np.linalg.eigvals(self.sysd.A - self.sysd.B @ K @ self.sysd.C)
        ev = ev[np.argsort(np.abs(ev - 1.0))][self.rigid:]     # drop the rigid-body modes
        return float(np.max(np.abs(ev)))

    def gain_margin(self, Kp, Kd, hi=64.0):
        if self.radius(Kp, Kd) >= 1.0:
            return 0.0
        lo = 1.0
        if self.radius(hi * Kp, hi * Kd) < 1.0:
            return hi
        for _ in range(40):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if self.radius(mid * Kp, mid * Kd) < 1.0 else (lo, mid)
        return lo

    def tracking(self, Kp, Kd, omega, alpha, beta):
        k = self.k
        K = np.hstack([Kp * np.eye(k), Kd * np.eye(k)])
        G = self.sysd(np.exp(1j * omega * self.h))       # (2k x k): [phi; phi_dot] per torque
        r = alpha * np.exp(1j * beta * np.arange(k))
        u = np.linalg.solve(np.eye(k) + K @ G, (Kp + 1j * omega * Kd) * r)
        phi = G[:k] @ u
        return r, phi


def analyse_inner_loop(Kp, Kd, params=None, omega=3.0, alpha=math.pi / 6, beta=math.pi / 3,
                       h=0.01):
    """The inner loop u = Kp (phi* - phi) + Kd (phi_dot* - phi_dot) on the linearised snake:

    * per joint, the classical view: L_i(s) = (Kp + Kd s) G_ii(s) e^{-s h/2} (other joints
      passive): gain and phase margins, crossover, closed-loop bandwidth;
    * the sampled MIMO loop exactly as the co-simulation runs it (ZOH at h, the controller
      reading phi and phi_dot): stability of the shape modes, the factor by which both gains
      can grow before it goes unstable, and the steady response to the travelling wave
      phi*_i = alpha sin(omega t + (i-1) beta) at the sample instants (z = e^{j omega h})."""
    params = params or SnakeParameters.uniform(DEFAULT_LINKS)
    plant = shape_plant(params)
    k = params.n - 1
    C = ct.tf([Kd, Kp], [1.0])
    delay = sampling_delay(h)
    gm, pm, wcp, bw = [], [], [], []
    for i in range(1, k + 1):
        G = joint_transfer_function(plant, i)
        g, p, _, wc = margins(C * G * delay)
        gm.append(g)
        pm.append(p)
        wcp.append(wc)
        bw.append(float(ct.bandwidth(ct.feedback(C * G, 1))))
    sampled = _Sampled(params, h)
    r, phi = sampled.tracking(Kp, Kd, omega, alpha, beta)
    return InnerLoop(Kp, Kd, gm, pm, wcp, bw, sampled.radius(Kp, Kd), sampled.gain_margin(Kp, Kd),
                     (np.abs(phi) / np.abs(r)).tolist(), (-np.degrees(np.angle(phi / r))).tolist(),
                     float(np.linalg.norm(r - phi) / np.linalg.norm(r)))


def _phase_margins_on_grid(Gjw, w, Kp, Kd, h):
    """Per-joint phase margins [deg] of (Kp + j w Kd) G_ii(jw) e^{-j w h/2} from a frequency
    grid (the lowest gain crossover; 180 if |L| never reaches 1).

    Not ``ct.stability_margins(ct.frd(L, w))``: it gives the same margins (85.435 deg for the
    paper's gains, as ``ct.margin`` on the transfer function) but is much slower on this grid,
    and the design's search calls this some hundred times."""
    L = (Kp + 1j * w * Kd)[:, None] * Gjw * np.exp(-0.5j * w * h)[:, None]
    out = []
    for i in range(L.shape[1]):
        mag = np.abs(L[:, i])
        cross = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))
        if cross.size == 0:
            out.append(180.0)
            continue
        j = cross[0]
        phase = np.degrees(np.unwrap(np.angle(L[:, i])))[j]
        out.append(float(180.0 + phase))
    return out


def design_inner_loop(params=None, omega=3.0, h=0.01, min_gain_margin=2.0, min_pm=45.0,
                      alpha=math.pi / 6, beta=math.pi / 3):
    """Minimise the travelling-wave tracking error of the sampled loop at ``omega`` over
    (Kp, Kd) subject to (a) a MIMO gain margin >= ``min_gain_margin`` of the sampled loop (both
    gains may double before it goes unstable) and (b) a phase margin >= ``min_pm`` on every
    joint's loop with the h/2 sampling delay. A log grid, then Nelder-Mead from its best point,
    on the linear model. Returns (Kp, Kd)."""
    from scipy.optimize import minimize
    params = params or SnakeParameters.uniform(DEFAULT_LINKS)
    sampled = _Sampled(params, h)
    plant = shape_plant(params)
    w = np.logspace(-1, 4, 3000)
    resp = plant(1j * w)                          # (k, k, len(w))
    Gjw = np.stack([resp[i, i, :] for i in range(params.n - 1)], axis=1)

    def cost(z):
        Kp, Kd = np.exp(z)
        r, phi = sampled.tracking(Kp, Kd, omega, alpha, beta)
        err = np.linalg.norm(r - phi) / np.linalg.norm(r)
        pm = min(_phase_margins_on_grid(Gjw, w, Kp, Kd, h))
        return (err + 10.0 * max(0.0, min_gain_margin - sampled.gain_margin(Kp, Kd)) ** 2
                + 1e-2 * max(0.0, min_pm - pm) ** 2)

    grid = [(cost(np.log([kp, kd])), kp, kd) for kp in np.logspace(1, 3.5, 26)
            for kd in np.logspace(0, 2, 21)]
    _, kp0, kd0 = min(grid)
    res = minimize(cost, np.log([kp0, kd0]), method="Nelder-Mead",
                   options={"xatol": 1e-5, "fatol": 1e-9, "maxiter": 400})
    return tuple(float(x) for x in np.exp(res.x))


# ----------------------------------------------------------------------------- outer loops
@dataclass
class OuterPlant:
    omega_op: float      # gait frequency giving v* in the straight open-loop gait [rad/s]
    K_v: float           # static gain d v / d omega at omega_op [m/s per rad/s]
    tau_v: float         # time constant of the speed response [s]
    K_xi: float          # static gain d xi_dot / d gamma at omega_op [1/s]
    L_xi: float          # effective delay of the turning-rate response to gamma [s]


def identify_outer_plant(ssp, v_ref=1.0, omegas=(0.6, 0.8, 1.0, 1.2), gamma=math.radians(4),
                         stop=30.0, inner=None):
    """From open-loop co-simulation runs (outer loop off, inner gains ``inner`` or the
    paper's): mean speed over the last 10 s at several omega -> omega_op (interpolated) and K_v
    (slope); tau_v from the 63 % rise of the gait-averaged speed at omega_op; K_xi from the
    turning rate (slope of xi over the last 10 s) at +-gamma, and L_xi as the time the averaged
    turning rate needs to reach 63 % of its final value."""
    from cosim.master import simulate
    from cosim.metrics import mean_over, phase_average
    extra = {f"controller.{k}": v for k, v in (inner or {}).items()}

    def run(omega, g=0.0):
        return simulate(ssp, "straight_gait", stop_time=stop,
                        start_values={**extra, "controller.omega0": omega, "controller.gamma0": g})

    def rise_time(t, y, final):
        ok = np.isfinite(y)
        return float(t[ok][np.argmax(y[ok] * np.sign(final) >= 0.632 * abs(final))])

    speeds = []
    for w in omegas:
        r = run(w)
        speeds.append(mean_over(r["time"], r["plant.v"], since=stop - 10.0))
    speeds = np.array(speeds)
    if not (speeds.min() <= v_ref <= speeds.max()):
        raise ValueError(f"v_ref={v_ref} is outside the identified speeds {speeds.round(3)}")
    omega_op = float(np.interp(v_ref, speeds, omegas))
    K_v = float(np.polyfit(omegas, speeds, 1)[0])
    r = run(omega_op)
    t = r["time"]
    avg = phase_average(t, r["plant.v"], r["controller.omega"])
    tau_v = rise_time(t, avg, float(np.nanmean(avg[t >= stop - 10.0])))
    rates, lag = [], 0.0
    for g in (gamma, -gamma):
        rg = run(omega_op, g)
        late = rg["time"] >= stop - 10.0
        rate = np.polyfit(rg["time"][late], rg["plant.xi"][late], 1)[0]
        rates.append(rate)
        xi_dot = np.gradient(phase_average(rg["time"], rg["plant.xi"], rg["controller.omega"]),
                             rg["time"])
        lag += 0.5 * rise_time(rg["time"], xi_dot, rate)
    K_xi = float((rates[0] - rates[1]) / (2 * gamma))
    return OuterPlant(omega_op, K_v, tau_v, K_xi, lag)


def design_outer_loops(plant: OuterPlant, settling=3.0, zeta=1.0, heading_pm=60.0):
    """Designs on the identified models (python-control checks the closed loops):

    speed: P_v = K_v / (tau s + 1), PI C_v = Kp + Ki/s, closed-loop poles s^2 + 2 zeta wn s + wn^2
    with wn = 4 / (zeta settling): Kp = (2 zeta wn tau - 1) / K_v, Ki = wn^2 tau / K_v; the
    nominal frequency is omega_op, so the integrator only removes the model error;
    heading: P_xi = K_xi e^{-L s} / s (gamma -> xi), proportional C_xi (sign: HEADING_SIGN),
    crossover w_c for a phase margin ``heading_pm``: 90 - w_c L (deg) = pm."""
    wn = 4.0 / (zeta * settling)
    Kp_v = max(0.0, (2 * zeta * wn * plant.tau_v - 1.0) / plant.K_v)
    Ki_v = wn ** 2 * plant.tau_v / plant.K_v
    w_c = math.radians(90.0 - heading_pm) / max(plant.L_xi, 1e-6)
    Kp_xi = w_c / abs(plant.K_xi)
    gains = {"omega0": plant.omega_op, "Kp_v": Kp_v, "Ki_v": Ki_v, "Kd_v": 0.0,
             "Kp_xi": Kp_xi, "Ki_xi": 0.0, "Kd_xi": 0.0}
    Pv = ct.tf([plant.K_v], [plant.tau_v, 1.0])
    Cv = ct.tf([Kp_v, Ki_v], [1.0, 0.0])
    num, den = ct.pade(plant.L_xi, 3)
    Pxi = ct.tf([abs(plant.K_xi)], [1.0, 0.0]) * ct.tf(num, den)
    checks = {"speed": ct.step_info(ct.feedback(Pv * Cv, 1)),
              "heading": ct.step_info(ct.feedback(Pxi * Kp_xi, 1)),
              "heading_margins": margins(Pxi * Kp_xi)}
    return gains, checks


def tune_heading_on_cosim(ssp, gains, candidates=(0.3, 0.5, 0.7, 1.0, 1.4), max_overshoot=10.0,
                          max_speed_settling=5.0, max_speed_error=1.0):
    """The heading plant's lag (the body takes a gait cycle to bend into a new offset) is not
    captured by an integrator model; starting from the model design, pick among ``candidates``
    the Kp_xi with the shortest co-simulated heading settling time that keeps the specs:
    overshoots <= ``max_overshoot`` %, speed settling <= ``max_speed_settling`` s, speed error
    <= ``max_speed_error`` %, heading error < 0.02 rad (the loops interact through the gait).
    Returns (Kp_xi, metrics of every candidate)."""
    from cosim.master import SimulationError, simulate
    from cosim.system import as_system
    from snake_system.body import snake_parameters

    from .report import closed_loop_metrics
    mass = float(snake_parameters(as_system(ssp), "closed_loop").m.sum())
    results = {}
    for kp in candidates:
        sv = {f"controller.{k}": v for k, v in {**gains, "Kp_xi": kp, "Kd_xi": 0.0}.items()}
        try:
            r = simulate(ssp, "closed_loop", start_values=sv)
            results[kp] = closed_loop_metrics(r, 1.0, math.pi / 4, mass)
        except SimulationError as exc:
            results[kp] = {"error": str(exc)}
    ok = {kp: m for kp, m in results.items() if "error" not in m
          and m["xi_overshoot"] <= max_overshoot and m["v_overshoot"] <= max_overshoot
          and m["v_settling"] <= max_speed_settling and abs(m["v_error"]) <= max_speed_error
          and abs(m["xi_error"]) < 0.02}
    if not ok:
        raise RuntimeError("no heading gain meets the specs; candidates: " + repr(results))
    best = min(ok, key=lambda kp: ok[kp]["xi_settling"])
    return best, results


# ----------------------------------------------------------------------------- gait
def optimise_gait(ssp, objective="speed", c_t=SnakeParameters.DEFAULTS["c_t"],
                  c_n=SnakeParameters.DEFAULTS["c_n"], omega=_PAPER.omega0, start=(_PAPER.alpha, _PAPER.beta),
                  stop=20.0, maxiter=40, min_speed=1.0):
    """alpha, beta of the open-loop gait (omega fixed) maximising the mean speed (last 10 s) or
    minimising the cost of transport at a mean speed >= ``min_speed`` (a tiny gait is cheap
    but goes nowhere), for friction c_t, c_n on every link: scipy Nelder-Mead over
    co-simulation runs. Returns (alpha, beta, value, evaluations)."""
    from scipy.optimize import minimize

    from cosim.master import SimulationError, simulate
    from cosim.metrics import cost_of_transport, mean_over
    from cosim.system import as_system
    from snake_system.body import snake_parameters
    params = snake_parameters(as_system(ssp), "straight_gait")
    links = range(1, params.n + 1)
    evaluations = []

    def f(z):
        alpha, beta = float(z[0]), float(z[1])
        if not (0.05 <= alpha <= 1.5 and 0.1 <= beta <= 2.5):
            return 1e3
        sv = {"controller.alpha": alpha, "controller.beta": beta, "controller.omega0": omega}
        sv.update({f"plant.c_t[{i}]": c_t for i in links})
        sv.update({f"plant.c_n[{i}]": c_n for i in links})
        try:
            r = simulate(ssp, "straight_gait", start_values=sv, stop_time=stop)
        except SimulationError:
            return 1e3
        t = r["time"]
        v = mean_over(t, r["plant.v"], since=stop - 10.0)
        cot = cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"], params.m.sum(),
                                t_from=stop - 10.0)[0]
        evaluations.append((alpha, beta, v, cot))
        return -v if objective == "speed" else cot + 10.0 * max(0.0, min_speed - v)

    res = minimize(f, np.array(start), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": maxiter,
                            "initial_simplex": [start, (start[0] * 1.4, start[1]), (start[0], start[1] * 1.4)]})
    value = -res.fun if objective == "speed" else res.fun
    return float(res.x[0]), float(res.x[1]), float(value), evaluations
