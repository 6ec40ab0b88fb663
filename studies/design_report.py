"""``python -m ssp design``: the controller analysis and design report (build/design/).

Runs :mod:`ssp.design` end to end: linearisation, inner-loop analysis and design, outer-loop
identification and design (checked on the co-simulation), gait optimisation; writes Bode plots,
step responses, before/after tracking, a gait map and ``index.md``; with ``--write-gains`` it
stores the tuned gains in ``experiments/tuned_gains.json``, which ``experiments.sets`` ships as the parameter
set ``tuned`` of system.ssp (rebuild to include a new design).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import control as ct
import numpy as np

from cosim.master import simulate
from cosim.metrics import tracking_error
from cosim.system import as_system
from experiments.sets import TUNED_GAINS
from fmu_framework.atomic import write_text
from snake_system.body import snake_parameters

from . import design
from .plots import pyplot, save_figure
from .report import closed_loop_metrics

TUNED_GAINS = TUNED_GAINS


def _tight_save(fig, path):
    fig.tight_layout()
    return save_figure(fig, path)


def run_design(ssp, out="build/design", write_gains=False, gait_iterations=30):
    """The controller design report: inner loop, its tracking in the co-simulation, outer
    loops, gait optimisation, joint transfer functions; ``out``/index.md and its figures.
    ``write_gains``: store the designed gains as the ``tuned`` set (experiments/tuned_gains.json)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = snake_parameters(as_system(ssp), "closed_loop")
    plant = design.shape_plant(params)
    Kp, Kd, a_paper, a_tuned = _inner_loop(params, plant, out)
    track = _tracking(ssp, params, Kp, Kd, out)
    outer_plant, gains, checks, model_kp_xi, candidates, m = _outer_loops(ssp, params, Kp, Kd, out)
    speed, cot = _gait_optimum(ssp, gait_iterations, out)
    if write_gains:
        data = {"note": "written by python -m ssp design --write-gains; see ssp/design_report.py",
                "gains": gains}
        write_text(TUNED_GAINS, lambda f: json.dump(data, f, indent=1))
    text = render(a_paper, a_tuned, track, outer_plant, gains, checks, model_kp_xi, candidates, m,
                  speed, cot, _joint_tfs(params, plant))
    write_text(out / "index.md", lambda f: f.write(text))
    return out / "index.md", gains


def _inner_loop(params, plant, out):
    """C_phi designed and analysed against the paper's gains; the Bode plot of both."""
    plt = pyplot()
    paper = design.PAPER_GAINS
    Kp, Kd = design.design_inner_loop(params)
    a_paper = design.analyse_inner_loop(paper["Kp_phi"], paper["Kd_phi"], params)
    a_tuned = design.analyse_inner_loop(Kp, Kd, params)
    w = np.logspace(-1, 3, 500)
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for label, (kp, kd) in (("paper", (paper["Kp_phi"], paper["Kd_phi"])), ("tuned", (Kp, Kd))):
        L = ct.tf([kd, kp], [1.0]) * design.joint_transfer_function(plant, 3) * design.sampling_delay(0.01)
        resp = L(1j * w)
        ax[0].loglog(w, np.abs(resp), label=f"{label}: Kp = {kp:.1f}, Kd = {kd:.2f}")
        ax[1].semilogx(w, np.degrees(np.unwrap(np.angle(resp))), label=label)
    ax[0].axhline(1, color="k", lw=0.5)
    ax[1].axhline(-180, color="k", lw=0.5)
    ax[0].set(title="inner loop of joint 3, L = C_phi G_33 e^{-s h/2} (linearised, straight posture)",
              ylabel="|L|")
    ax[1].set(xlabel="omega [rad/s]", ylabel="phase [deg]")
    ax[0].legend()
    for x in ax:
        x.grid(alpha=0.3, which="both")
    _tight_save(fig, out / "bode_inner.png")
    return Kp, Kd, a_paper, a_tuned


def _tracking(ssp, params, Kp, Kd, out) -> dict:
    """Joint tracking with the paper's and the designed C_phi in the co-simulation (open-loop
    gait, omega = 3): RMS error and torques after 5 s; the plot of joint 3."""
    plt = pyplot()
    straight = {name: simulate(ssp, "straight_gait", start_values=sv, stop_time=10.0)
                for name, sv in (("paper", {}), ("tuned", {"controller.Kp_phi": Kp, "controller.Kd_phi": Kd}))}
    fig, ax = plt.subplots(figsize=(8, 4))
    track = {}
    for name, r in straight.items():
        t = r["time"]
        ax.plot(t, r["plant.phi[3]"], label=f"phi3, {name} gains")
        late = t >= 5.0
        e = np.array([r[f"controller.phi_ref[{i}]"][late] - r[f"plant.phi[{i}]"][late] for i in range(1, params.n)])
        track[name] = {"rms": tracking_error(e, 0.0),
                       "u_peak": float(max(np.abs(r[f"controller.u[{i}]"]).max() for i in range(1, params.n))),
                       "u_steady": float(max(np.abs(r[f"controller.u[{i}]"][late]).max() for i in range(1, params.n)))}
    ax.plot(straight["paper"]["time"], straight["paper"]["controller.phi_ref[3]"], "k:", label="phi3*")
    ax.set(title="joint 3 tracking, open-loop gait omega = 3 rad/s (co-simulation)", xlabel="t [s]",
           ylabel="phi [rad]")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))      # beside: the curves fill the axes
    ax.grid(alpha=0.3)
    _tight_save(fig, out / "tracking.png")
    return track


def _outer_loops(ssp, params, Kp, Kd, out):
    """C_v and C_xi designed on the identified outer plant (with the designed C_phi), C_xi tuned
    on the co-simulation; the closed loops of both gain sets and their step plot."""
    plt = pyplot()
    inner = {"Kp_phi": Kp, "Kd_phi": Kd}
    outer_plant = design.identify_outer_plant(ssp, inner=inner)
    gains, checks = design.design_outer_loops(outer_plant)
    gains.update(inner)
    model_kp_xi = gains["Kp_xi"]
    kp_xi, candidates = design.tune_heading_on_cosim(ssp, gains)
    gains["Kp_xi"] = kp_xi
    runs = {"paper": simulate(ssp, "closed_loop"),
            "tuned": simulate(ssp, "closed_loop", start_values={f"controller.{k}": v for k, v in gains.items()})}
    m = {name: closed_loop_metrics(r, 1.0, math.pi / 4, float(params.m.sum())) for name, r in runs.items()}
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    for name, r in runs.items():
        ax[0].plot(r["time"], r["plant.v"], label=name)
        ax[1].plot(r["time"], r["plant.xi"], label=name)
    ax[0].axhline(1.0, color="k", ls="--")
    ax[1].axhline(math.pi / 4, color="k", ls="--")
    ax[0].set(title="speed v, closed loop (co-simulation)", xlabel="t [s]", ylabel="v [m/s]")
    ax[1].set(title="heading xi, closed loop", xlabel="t [s]", ylabel="xi [rad]")
    for x in ax:
        x.legend()
        x.grid(alpha=0.3)
    _tight_save(fig, out / "steps.png")
    return outer_plant, gains, checks, model_kp_xi, candidates, m


def _gait_optimum(ssp, gait_iterations, out):
    """The gait (alpha, beta) of the largest speed and of the least cost of transport, and the
    map of the optimiser's runs."""
    plt = pyplot()
    speed = design.optimise_gait(ssp, "speed", maxiter=gait_iterations)
    cot = design.optimise_gait(ssp, "cot", maxiter=gait_iterations)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for x, (a, b, _best, ev), key, title in ((ax[0], speed, 2, "mean speed [m/s]"),
                                            (ax[1], cot, 3, "cost of transport")):
        ev = np.array(ev)
        sc = x.scatter(ev[:, 0], ev[:, 1], c=ev[:, key], cmap="viridis")
        x.plot(a, b, "r*", ms=14, label="optimum")
        x.plot(math.pi / 6, math.pi / 3, "wo", mec="k", label="paper gait")
        x.set(xlabel="alpha [rad]", ylabel="beta [rad]", title=f"{title} over the optimiser's runs")
        x.legend()
        fig.colorbar(sc, ax=x)
    _tight_save(fig, out / "gait_map.png")
    return speed, cot


def _joint_tfs(params, plant) -> list:
    """(joint, |G_ii(3j)|, its phase [deg], B_ii of eq. (8)) at the straight posture."""
    from plant_fmu.snake_plant import SnakeModel
    model = SnakeModel(params)
    B = model.D @ np.linalg.solve(np.diag(model.J) + model.H, model.D.T)   # eq. (8) at theta = 0
    joint_tfs = []
    for i in range(1, params.n):
        G = design.joint_transfer_function(plant, i)
        g = complex(G(3.0j))
        joint_tfs.append((i, abs(g), math.degrees(math.atan2(g.imag, g.real)), B[i - 1, i - 1]))
    return joint_tfs


def _f(x, d=1):
    return f"{x:.{d}f}"


def render(a_paper, a_tuned, track, op, gains, checks, model_kp_xi, candidates, m, opt_v, opt_c,
           joint_tfs=()) -> str:
    """The design report's Markdown: plant, inner loop, outer loops, gait optimisation."""
    lines = ["# Controller analysis and design", "", *_plant_section(joint_tfs),
             *_inner_section(a_paper, a_tuned, track),
             *_outer_section(op, gains, checks, model_kp_xi, candidates, m),
             *_gait_section(opt_v, opt_c)]
    return "\n".join(lines) + "\n"


def _plant_section(joint_tfs) -> list[str]:
    return [
        "## Plant: per-joint transfer functions u_i -> phi_i (linearised, straight posture at rest)",
        "",
        "G_ii(s) has one integrator (the free rotation of the body) and tends to B_ii / s^2 at high "
        "frequency, B = D F^-1 D^T of eq. (8).",
        "",
        "| joint | abs G_ii(j3) [rad/(N.m)] | phase at 3 rad/s [deg] | B_ii [1/(kg m^2)] |",
        "|---|---|---|---|",
        *[f"| {i} | {mag:.4f} | {ph:.1f} | {b:.3f} |" for i, mag, ph, b in joint_tfs],
        "",
    ]


def _inner_section(a_paper, a_tuned, track) -> list[str]:
    f = _f
    return [
        "## Inner loop C_phi (linearised at the straight posture, sampled at h = 0.01 s)",
        "",
        "| | paper (Kp 39.58, Kd 9.14) | tuned |",
        "|---|---|---|",
        f"| Kp, Kd | {a_paper.Kp:.2f}, {a_paper.Kd:.3f} | {a_tuned.Kp:.2f}, {a_tuned.Kd:.3f} |",
        f"| phase margin per joint [deg] (h/2 delay) | {', '.join(f(x) for x in a_paper.pm)} | {', '.join(f(x) for x in a_tuned.pm)} |",
        f"| gain margin per joint | {', '.join(f(x, 2) for x in a_paper.gm)} | {', '.join(f(x, 2) for x in a_tuned.gm)} |",
        f"| closed-loop bandwidth per joint [rad/s] | {', '.join(f(x) for x in a_paper.bandwidth)} | {', '.join(f(x) for x in a_tuned.bandwidth)} |",
        f"| sampled MIMO loop: gain margin (both gains) | {a_paper.mimo_gain_margin:.2f} | {a_tuned.mimo_gain_margin:.2f} |",
        f"| travelling wave at omega = 3: amplitude ratio | {', '.join(f(x, 2) for x in a_paper.amplitude_ratio)} | {', '.join(f(x, 2) for x in a_tuned.amplitude_ratio)} |",
        f"| phase lag [deg] | {', '.join(f(x) for x in a_paper.phase_lag_deg)} | {', '.join(f(x) for x in a_tuned.phase_lag_deg)} |",
        f"| tracking error (linear, complex amplitudes) | {100 * a_paper.tracking_error:.0f} % | {100 * a_tuned.tracking_error:.0f} % |",
        f"| co-simulation, open-loop gait: RMS phi* - phi (5-10 s) | {track['paper']['rms']:.3f} rad | {track['tuned']['rms']:.3f} rad |",
        f"| co-simulation: peak torque (start-up) / steady peak | {track['paper']['u_peak']:.0f} / {track['paper']['u_steady']:.0f} N.m | {track['tuned']['u_peak']:.0f} / {track['tuned']['u_steady']:.0f} N.m |",
        "",
        "Method: minimise the tracking error of the sampled MIMO loop at omega0 over (Kp, Kd) with "
        "the constraints phase margin >= 45 deg per joint and MIMO gain margin >= 2 (log grid, "
        "then Nelder-Mead). The sampled loop limits Kd (B Kd h must stay well below 2: B's largest "
        "eigenvalue is 10.4), so the gain goes into Kp. Cost: a start-up torque peak several times "
        "the paper's (the error at t = 0 is alpha sin((i-1) beta)).",
        "",
        "![Bode](bode_inner.png)", "", "![tracking](tracking.png)", "",
    ]


def _outer_section(op, gains, checks, model_kp_xi, candidates, m) -> list[str]:
    lines = [
        "## Outer loops",
        "",
        f"Identified from open-loop co-simulation runs with the tuned inner loop: v* = 1 m/s needs "
        f"omega_op = {op.omega_op:.3f} rad/s; d v / d omega = {op.K_v:.3f} m/s per rad/s; speed "
        f"rise time constant {op.tau_v:.2f} s; turning rate d xi_dot / d gamma = {op.K_xi:.3f} 1/s "
        f"(negative: a positive gamma turns clockwise); turning-rate lag {op.L_xi:.2f} s.",
        "",
        f"Speed: PI by pole placement on K_v / (tau s + 1) (zeta = 1, settling 3 s) around omega_op: "
        f"Kp_v = {gains['Kp_v']:.3f}, Ki_v = {gains['Ki_v']:.3f}, omega0 = {gains['omega0']:.3f} "
        f"(linear check: overshoot {checks['speed']['Overshoot']:.1f} %, settling "
        f"{checks['speed']['SettlingTime']:.2f} s). Heading: proportional; the integrator-plus-delay "
        f"model with a 60 deg phase margin gives Kp_xi = {model_kp_xi:.3f} (slow: the identified "
        "lag includes the gait's start-up); the co-simulation candidates below pick "
        f"Kp_xi = {gains['Kp_xi']:.2f}.",
        "",
        "| Kp_xi | xi overshoot | xi settling | xi final error |",
        "|---|---|---|---|",
    ]
    for kp, r in candidates.items():
        if "error" in r:
            lines.append(f"| {kp:.2f} | failed: {r['error'][:60]} | | |")
        else:
            lines.append(f"| {kp:.2f} | {r['xi_overshoot']:.1f} % | {r['xi_settling']:.1f} s | {r['xi_error']:+.3f} rad |")
    return lines + [
        "",
        "Specs of the tuned set (checked by tests/ssp/test_design.py on the co-simulation): speed "
        "overshoot <= 10 %, settling <= 5 s, steady error <= 1 %; heading overshoot <= 10 %, final "
        "error <= 0.02 rad. A heading settling <= 5 s was not reached together with them: faster "
        "heading gains slow the speed loop down (the loops interact through the gait) and raise "
        "the torque peak, so the table's fastest admissible gain is used.",
        "",
        "| closed loop (co-simulation) | paper gains | tuned |",
        "|---|---|---|",
        f"| v final (v* = 1) | {m['paper']['v_final']:.3f} | {m['tuned']['v_final']:.3f} |",
        f"| v overshoot / settling | {m['paper']['v_overshoot']:.1f} % / {m['paper']['v_settling']:.1f} s | {m['tuned']['v_overshoot']:.1f} % / {m['tuned']['v_settling']:.1f} s |",
        f"| xi final (xi* = 0.785) | {m['paper']['xi_final']:.3f} | {m['tuned']['xi_final']:.3f} |",
        f"| xi overshoot / settling | {m['paper']['xi_overshoot']:.1f} % / {m['paper']['xi_settling']:.1f} s | {m['tuned']['xi_overshoot']:.1f} % / {m['tuned']['xi_settling']:.1f} s |",
        f"| joint tracking RMS (last 5 s) | {m['paper']['tracking_rms']:.3f} rad | {m['tuned']['tracking_rms']:.3f} rad |",
        f"| peak torque | {m['paper']['u_max']:.0f} N.m | {m['tuned']['u_max']:.0f} N.m |",
        "",
        "![steps](steps.png)",
        "",
    ]


def _gait_section(opt_v, opt_c) -> list[str]:
    default_v = next((e for e in opt_v[3] if abs(e[0] - math.pi / 6) < 1e-9 and abs(e[1] - math.pi / 3) < 1e-9), None)
    return [
        "## Gait optimisation (open loop, omega = 3 rad/s, c_t = 0.1, c_n = 10)",
        "",
        "| objective | alpha | beta | value | paper gait (pi/6, pi/3) |",
        "|---|---|---|---|---|",
        f"| max mean speed | {opt_v[0]:.3f} | {opt_v[1]:.3f} | {opt_v[2]:.3f} m/s | "
        f"{default_v[2]:.3f} m/s |" if default_v else f"| max mean speed | {opt_v[0]:.3f} | {opt_v[1]:.3f} | {opt_v[2]:.3f} m/s | |",
        f"| min cost of transport at v >= 1 m/s | {opt_c[0]:.3f} | {opt_c[1]:.3f} | {opt_c[2]:.4f} | "
        f"{default_v[3]:.4f} |" if default_v else f"| min cost of transport | {opt_c[0]:.3f} | {opt_c[1]:.3f} | {opt_c[2]:.4f} | |",
        "",
        "Nelder-Mead over co-simulation runs (20 s each); the map shows every run it made. "
        "`python -m ssp sweep-example gait-map` gives the full alpha x beta grid.",
        "",
        "![gait map](gait_map.png)",
    ]


def create_command_parser(parser):
    """``design``: controller analysis and design with python-control, and its report."""
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--out", default="build/design", help="output folder (default build/design)")
    parser.add_argument("--write-gains", action="store_true",
                        help="store the tuned gains in experiments/tuned_gains.json (the 'tuned' parameter set)")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    ensure_built(args.ssp)
    index, gains = run_design(args.ssp, args.out, write_gains=args.write_gains)
    print(f"wrote {index}; tuned gains: " + ", ".join(f"{k}={v:.4g}" for k, v in gains.items()))
