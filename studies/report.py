"""Reproduce the paper: Fig. 4-9 and 12-15, an animation, and its figures of merit side by side.

``python -m ssp report [--ssp build/system.ssp] [--out build/report]`` writes::

    index.md                      the report: figures, metrics table, differences and reasons
    fig04.png ... fig15.png        the paper's figures (4-7: serpenoid curves, eq. 9-13;
                                   8/9, 12-15: runs of system.ssp through the FMUs)
    snake.gif                     the closed loop, body drawn link by link
    data/<scenario>.csv           every run (``cosim.master`` CSV with a .meta.json of units)
    data/figNN.csv                the exact numbers each figure plots
    beyond_*.png, pegs.gif        "Beyond the paper": the ground scenarios (studies/beyond.py)

All simulation data come from ``cosim.master.simulate`` on ``system.ssp``; the figure-data CSVs
are cut from the run CSVs (tests/studies/test_report.py checks that they match).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controller_fmu.snake_controller.gait import serpenoid_curve, serpenoid_segments
from cosim import metrics
from cosim.master import simulate
from cosim.results import read_csv
from cosim.system import as_system
from experiments.sets import PARAMETER_SETS
from fmu_framework.atomic import write_text
from snake_system.body import links_in_result, snake_parameters
from snake_system.plots import body

from .options import positive_int
from .plots import animation, pyplot, save_figure, viewer_link, write_table

PAPER = {"v_overshoot": 30.0, "v_settling": 5.0, "xi_overshoot": 15.0, "xi_settling": 8.0}
TURNING_STOP = 60.0


def gait_period(r):
    """Gait period of the last 5 s (2 pi / mean omega)."""
    omega = metrics.mean_over(r["time"], r["controller.omega"], last=5.0)
    return 2 * math.pi / abs(omega)


# ----------------------------------------------------------------------------- figures 4-7
def figure_serpenoids(out):
    """Fig. 4-7: serpenoid curves, eq. (9)-(13)."""
    plt = pyplot()
    s = np.linspace(0.0, 1.0, 2001)
    families = {
        "fig04": ("Fig. 4: b = 2 pi, c = 0", [(a, 2 * math.pi, 0.0, f"a = {a:.3g}")
                                               for a in (math.pi / 6, math.pi / 4, math.pi / 3, math.pi / 2)]),
        "fig05": ("Fig. 5: a = pi/2, c = 0", [(math.pi / 2, b, 0.0, f"b = {b / math.pi:g} pi")
                                               for b in (math.pi, 2 * math.pi, 4 * math.pi, 6 * math.pi)]),
        "fig06": ("Fig. 6: a = pi/2, b = 10 pi", [(math.pi / 2, 10 * math.pi, c, f"c = {c:g}")
                                                   for c in (0.0, 2.0, 5.0, 10.0)]),
    }
    written = []
    for key, (title, curves) in families.items():
        fig, ax = plt.subplots(figsize=(6, 4.5))
        columns = {"s": s}
        for j, (a, b, c, label) in enumerate(curves):
            x, y = serpenoid_curve(a, b, c, s)
            ax.plot(x, y, label=label)
            columns[f"x{j}"], columns[f"y{j}"] = x, y
        ax.set(title=f"{title} (eq. 9-10)", xlabel="x", ylabel="y")
        ax.axis("equal")
        ax.legend()
        ax.grid(alpha=0.3)
        written.append(save_figure(fig, out / f"{key}.png"))
        write_table(out / "data" / f"{key}.csv", columns)
    # Fig. 7: a curve and its 4-segment approximation, eq. (12)-(13)
    a, b, c = math.pi / 3, 2 * math.pi, 0.0
    fig, ax = plt.subplots(figsize=(6, 4))
    x, y = serpenoid_curve(a, b, c, s)
    xs, ys, _ = serpenoid_segments(a, b, c, 4)
    ax.plot(x, y, label="serpenoid curve, eq. (9)-(10)")
    ax.plot(xs, ys, "o-", label="4 segments, eq. (12)-(13)")
    ax.set(title="Fig. 7: a = pi/3, b = 2 pi, c = 0", xlabel="x", ylabel="y")
    ax.axis("equal")
    ax.legend()
    ax.grid(alpha=0.3)
    written.append(save_figure(fig, out / "fig07.png"))
    write_table(out / "data" / "fig07_segments.csv", {"x": xs, "y": ys})
    return written


# ----------------------------------------------------------------------------- run figures
def figure_path(r, out, key, title, snapshots=6):
    """A path figure (Fig. 8, 9, 15): the centre of mass and the body at a few instants, at one
    scale in x and y, the figure shaped like the region the body covers (a straight run is a
    wide, low figure, not a square with empty space above and below)."""
    plt = pyplot()
    bodies = [body(r, k) for k in np.linspace(0, len(r) - 1, snapshots).astype(int)]
    xs = np.concatenate([r["plant.w_x"], *[ex for ex, _ in bodies]])
    ys = np.concatenate([r["plant.w_y"], *[ey for _, ey in bodies]])
    margin = 2.0
    dx = np.ptp(xs) + 2 * margin
    dy = max(np.ptp(ys) + 2 * margin, dx / 4)              # at most 4:1, so the labels fit
    width = 8.0
    fig, ax = plt.subplots(figsize=(width, min(6.5, width * dy / dx + 1.0)),
                           layout="constrained")
    ax.plot(r["plant.w_x"], r["plant.w_y"], "k-", lw=1, label="centre of mass")
    for ex, ey in bodies:
        ax.plot(ex, ey, "-", lw=2.5, solid_capstyle="round")
        ax.plot(ex[-1], ey[-1], "o", ms=4, color="k")            # head
    cy = 0.5 * (ys.min() + ys.max())
    ax.set(title=title, xlabel="x [m]", ylabel="y [m]", xlim=(xs.min() - margin, xs.max() + margin),
           ylim=(cy - dy / 2, cy + dy / 2), aspect="equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    write_table(out / "data" / f"{key}.csv", {"time": r["time"], "w_x": r["plant.w_x"], "w_y": r["plant.w_y"]})
    return save_figure(fig, out / f"{key}.png")


def figure_step(r, out, key, signal, ref, label, unit, fig_no):
    """A step figure (Fig. 12, 13): the signal, its gait-cycle average and the set-point."""
    plt = pyplot()
    t, y = r["time"], r[f"plant.{signal}"]
    avg = metrics.phase_average(t, y, r["controller.omega"])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, y, lw=1, label=label)
    ax.plot(t, avg, lw=2, label=f"{label}, gait-cycle average")
    ax.axhline(ref, color="k", ls="--", label=f"{label}*")
    ax.set(title=f"Fig. {fig_no}: {label}(t), closed loop", xlabel="t [s]", ylabel=f"{label} [{unit}]")
    ax.grid(alpha=0.3)
    ax.legend()
    write_table(out / "data" / f"{key}.csv", {"time": t, signal: y, f"{signal}_average": avg,
                                         f"{signal}_ref": np.full_like(t, ref)})
    return save_figure(fig, out / f"{key}.png")


def figure_joints(r, out):
    """Fig. 14: the joint angles and their references."""
    plt = pyplot()
    t = r["time"]
    k = links_in_result(r) - 1
    fig, ax = plt.subplots(figsize=(8, 4.5))
    columns = {"time": t}
    for i in range(1, k + 1):
        line, = ax.plot(t, r[f"plant.phi[{i}]"], lw=1.2, label=f"phi{i}")
        ax.plot(t, r[f"controller.phi_ref[{i}]"], lw=0.8, ls=":", color=line.get_color())
        columns[f"phi[{i}]"] = r[f"plant.phi[{i}]"]
        columns[f"phi_ref[{i}]"] = r[f"controller.phi_ref[{i}]"]
    ax.set(title="Fig. 14: joint angles phi_i (solid) and phi*_i (dotted), closed loop",
           xlabel="t [s]", ylabel="phi [rad]")
    ax.grid(alpha=0.3)
    ax.legend(ncol=k, fontsize=8)
    write_table(out / "data" / "fig14.csv", columns)
    return save_figure(fig, out / "fig14.png")


# ----------------------------------------------------------------------------- metrics
def closed_loop_metrics(r, v_ref, xi_ref, mass):
    """Figures of merit of a closed-loop run (``mass``: the snake's total mass, for the cost of
    transport)."""
    t = r["time"]
    period = gait_period(r)
    omega = r["controller.omega"]
    v_final, v_os, v_ts = metrics.step_metrics(t, metrics.phase_average(t, r["plant.v"], omega), y0=0.0)
    xi_final, xi_os, xi_ts = metrics.step_metrics(t, metrics.phase_average(t, r["plant.xi"], omega), y0=0.0)
    _, v_os_raw, v_ts_raw = metrics.step_metrics(t, r["plant.v"], y0=0.0)
    _, xi_os_raw, xi_ts_raw = metrics.step_metrics(t, r["plant.xi"], y0=0.0)
    n = links_in_result(r)
    late = t >= t[-1] - 5.0
    phi = np.array([r[f"plant.phi[{i}]"][late] for i in range(1, n)])
    ref = np.array([r[f"controller.phi_ref[{i}]"][late] for i in range(1, n)])
    cot, work, dist = metrics.cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"],
                                                mass=mass, t_from=t[-1] - 10.0)
    return {"v_final": v_final, "v_error": (v_final - v_ref) / v_ref * 100, "v_overshoot": v_os,
            "v_settling": v_ts, "v_overshoot_raw": v_os_raw, "v_settling_raw": v_ts_raw,
            "xi_overshoot_raw": xi_os_raw, "xi_settling_raw": xi_ts_raw, "xi_final": xi_final, "xi_error": xi_final - xi_ref,
            "xi_overshoot": xi_os, "xi_settling": xi_ts, "tracking_rms": metrics.tracking_error(ref, phi),
            "cot": cot, "work": work, "distance": dist, "period": period,
            "u_max": float(max(np.abs(r[f"controller.u[{i}]"]).max() for i in range(1, n)))}


def open_loop_metrics(straight, turning, mass):
    """Speed, heading drift and cost of transport of the straight gait, and the turning gait's
    circle."""
    t = straight["time"]
    cot, work, dist = metrics.cost_of_transport(t, straight["plant.power"], straight["plant.w_x"],
                                                straight["plant.w_y"], mass=mass, t_from=t[-1] - 10.0)
    tt = turning["time"]
    sel = tt >= 5.0
    cx, cy, R, resid = metrics.fit_circle(turning["plant.w_x"][sel], turning["plant.w_y"][sel])
    laps = (turning["plant.xi"][-1] - turning["plant.xi"][0]) / (2 * math.pi)
    return {"straight_mean_v": metrics.mean_over(t, straight["plant.v"], last=10.0), "straight_cot": cot,
            "straight_heading_drift": metrics.mean_over(t, straight["plant.xi"], last=10.0),
            "turning_radius": R, "turning_residual": resid / R, "turning_laps": laps,
            "turning_mean_v": metrics.mean_over(tt, turning["plant.v"], since=5.0)}


# ----------------------------------------------------------------------------- report
VARIANTS = [
    ("paper gains, omega0 = 3, T_f = 0.01 s, h = 0.01 s (default)", {}),
    ("no derivative filter, T_f = 0", {"controller.T_f": 0.0}),
    ("derivative filter T_f = 0.2 s", {"controller.T_f": 0.2}),
    ("no nominal frequency, omega0 = 0 (pure PD sets omega)", {"controller.omega0": 0.0}),
    ("integral speed action, Ki_v = 5", {"controller.Ki_v": 5.0}),
    ("sampling h = 0.005 s", {"step": 0.005}),
]


def progress(message):
    """One line on stderr per stage of the report (it runs for a minute or more)."""
    import sys
    print(f"report: {message}", file=sys.stderr, flush=True)


def build_report(ssp, out="build/report", frames=100, variants=True, beyond=True):
    """Run the scenarios, write every figure, the GIF, the data and index.md. Returns the paths."""
    out = Path(out)
    (out / "data").mkdir(parents=True, exist_ok=True)
    closed_values = PARAMETER_SETS["closed_loop"]
    system = as_system(ssp)
    mass = float(snake_parameters(system, "closed_loop").m.sum())
    runs = {}
    for name, stop in (("straight_gait", None), ("turning_gait", TURNING_STOP), ("closed_loop", None)):
        progress(f"running {name}")
        simulate(ssp, name, stop_time=stop, output=out / "data" / f"{name}.csv")
        runs[name] = read_csv(out / "data" / f"{name}.csv")       # figures from the CSVs
    progress("figures 4-15 and snake.gif")
    files = figure_serpenoids(out)
    files.append(figure_path(runs["straight_gait"], out, "fig08",
                             "Fig. 8: open-loop gait, gamma = 0 (straight line), 20 s"))
    files.append(figure_path(runs["turning_gait"], out, "fig09",
                             f"Fig. 9: open-loop gait, gamma = 10 deg (circle), {TURNING_STOP:g} s"))
    cl = runs["closed_loop"]
    files.append(figure_step(cl, out, "fig12", "v", closed_values["v_ref"], "v", "m/s", 12))
    files.append(figure_step(cl, out, "fig13", "xi", closed_values["xi_ref"], "xi", "rad", 13))
    files.append(figure_joints(cl, out))
    files.append(figure_path(cl, out, "fig15", "Fig. 15: body shapes while heading to pi/4", snapshots=8))
    files.append(animation(cl, out, frames=frames))
    m = closed_loop_metrics(cl, closed_values["v_ref"], closed_values["xi_ref"], mass)
    ol = open_loop_metrics(runs["straight_gait"], runs["turning_gait"],
                           float(snake_parameters(system, "straight_gait").m.sum()))
    rows = []
    if variants:
        progress(f"{len(VARIANTS)} variants of the closed loop")
        for label, change in VARIANTS:
            change = dict(change)
            step = change.pop("step", None)
            r = simulate(ssp, "closed_loop", start_values=change, step_size=step)
            rows.append((label, closed_loop_metrics(r, closed_values["v_ref"], closed_values["xi_ref"], mass)))
    text = render(m, ol, rows, snake_parameters(system, "closed_loop"))
    page, link = viewer_link([(cl, "closed loop")], out / "closed_loop.html", "the closed loop")
    files.append(page)
    text = text.replace("![the closed loop](snake.gif)\n", "![the closed loop](snake.gif)\n" + link, 1)
    if beyond:
        more, section = _beyond(ssp, out, frames)
        files += more
        text += section
    index = write_text(out / "index.md", lambda f: f.write(text))
    return [index, *files]


def _beyond(ssp, out, frames) -> tuple[list, str]:
    """The sections beyond the paper: the ground scenarios, the path following, the continuous
    loop, the obstacle-aided locomotion (each where its archive is beside ``ssp``)."""
    from .beyond import beyond_the_paper
    from .path_following import path_following_section
    progress("beyond the paper: ground scenarios and the peg-spacing sweep")
    files, text = beyond_the_paper(ssp, out, frames=frames)
    path_ssp = Path(ssp).with_name("path_following.ssp")
    if path_ssp.exists():
        progress("path following: both laws on four paths, the Delta and sigma sweeps")
        more, section = path_following_section(path_ssp, out)
        files, text = files + more, text + section
    more, section = _continuous(ssp, out)
    files, text = files + more, text + section
    from .fit_study import fit_section
    progress("fitting the model to a recorded run")
    more, section = fit_section(ssp, out)
    files, text = files + more, text + section
    obstacle_ssp = Path(ssp).with_name("obstacle_aided.ssp")
    if obstacle_ssp.exists():
        from .obstacles import obstacle_section
        progress("obstacle-aided locomotion: both gaits in 10 fields and 4 lattices, on two grounds")
        more, section = obstacle_section(obstacle_ssp, out, frames=frames)
        files, text = files + more, text + section
    return files, text


def _continuous(ssp, out) -> tuple[list, str]:
    """The continuous loop (Model Exchange) against the sampled one, where the FMUs have it."""
    from cosim.continuous import NoModelExchange

    from .continuous import continuous_section
    progress("the continuous loop (Model Exchange) against the sampled loop")
    try:
        return continuous_section(ssp, out)
    except NoModelExchange as exc:
        return [], f"\n## The continuous loop against the sampled loop\n\nNot run: {exc}.\n"


def render(m, ol, rows, params) -> str:
    """The report's Markdown: the figures, the figures of merit against the paper's, and (with
    ``rows``, the variants) where the model differs from the paper and why."""
    lines = [*_intro(m, params), *_figures_of_merit(m, ol, params)]
    if rows:
        lines += _differences(rows, ol)
    return "\n".join(lines) + "\n"


def _intro(m, params) -> list[str]:
    return [
        "# Reproducing Nguyen Van Phuoc, *Modeling and control of snake robots*",
        "",
        "Every simulated number and figure below comes from runs of `system.ssp` through the two "
        "FMUs with the project master (`cosim.master.simulate`, Gauss-Seidel, h = 0.01 s); the runs "
        "are in `data/*.csv` and each figure's numbers in `data/figNN.csv`. Plant and gait are the "
        f"paper's (n = {params.n}, m = {params.m[0]:g} kg, l = {params.l[0]:g} m, c_t = {params.c_t[0]:g}, "
        f"c_n = {params.c_n[0]:g}, alpha = pi/6, beta = pi/3, "
        "omega0 = 3 rad/s); closed loop v* = 1 m/s, xi* = pi/4 with the paper's gains.",
        "",
        "## Figures",
        "",
        "| | |", "|---|---|",
        "| ![Fig. 4](fig04.png) | ![Fig. 5](fig05.png) |",
        "| ![Fig. 6](fig06.png) | ![Fig. 7](fig07.png) |",
        "| ![Fig. 8](fig08.png) | ![Fig. 9](fig09.png) |",
        "| ![Fig. 12](fig12.png) | ![Fig. 13](fig13.png) |",
        "| ![Fig. 14](fig14.png) | ![Fig. 15](fig15.png) |",
        "",
        "![the closed loop](snake.gif)",
        "",
    ]


def _figures_of_merit(m, ol, params) -> list[str]:
    return [
        "## Figures of merit",
        "",
        "Step figures are computed on the gait-cycle average (the average over one cycle of the "
        "gait phase Phi, dPhi/dt = omega, centred on each instant: it removes the gait ripple "
        "while omega changes; the steady gait period is "
        f"{m['period']:.1f} s); final value = mean of the last 5 s; overshoot relative to the step "
        "from 0; settling = entering a +-5 % band (of the step) for good.",
        "",
        "| quantity | paper | this model |",
        "|---|---|---|",
        f"| speed v: overshoot | about {PAPER['v_overshoot']:g} % | {m['v_overshoot']:.1f} % |",
        f"| speed v: settling time (5 % band) | about {PAPER['v_settling']:g} s | {m['v_settling']:.1f} s |",
        f"| speed v: final value (v* = 1 m/s) | reaches v* (Fig. 12) | {m['v_final']:.3f} m/s ({m['v_error']:+.1f} %) |",
        f"| speed v, raw signal (ripple included): overshoot, settling | — | {m['v_overshoot_raw']:.1f} %, {m['v_settling_raw']:.1f} s |",
        f"| heading xi: overshoot | about {PAPER['xi_overshoot']:g} % | {m['xi_overshoot']:.1f} % |",
        f"| heading xi: settling time (5 % band) | about {PAPER['xi_settling']:g} s | {m['xi_settling']:.1f} s |",
        f"| heading xi, raw signal: overshoot, settling | — | {m['xi_overshoot_raw']:.1f} %, {m['xi_settling_raw']:.1f} s |",
        f"| heading xi: final value (xi* = pi/4 = 0.785) | reaches xi* (Fig. 13) | {m['xi_final']:.3f} rad ({m['xi_error']:+.3f} rad) |",
        f"| inner loop: RMS of phi* - phi, last 5 s | tracks (Fig. 14) | {m['tracking_rms']:.3f} rad ({100 * m['tracking_rms'] / (math.pi / 6):.0f} % of alpha) |",
        f"| closed loop: largest joint torque | — | {m['u_max']:.0f} N.m |",
        f"| closed loop: cost of transport, last 10 s | — | {m['cot']:.3f} ({m['work']:.1f} J over {m['distance']:.1f} m) |",
        f"| straight gait (Fig. 8): mean speed, last 10 s | moves straight | {ol['straight_mean_v']:.3f} m/s, heading {ol['straight_heading_drift']:+.3f} rad |",
        f"| straight gait: cost of transport, last 10 s | — | {ol['straight_cot']:.3f} |",
        f"| turning gait gamma = 10 deg (Fig. 9): radius | a circle | R = {ol['turning_radius']:.2f} m "
        f"(fit residual {100 * ol['turning_residual']:.1f} % of R, {abs(ol['turning_laps']):.2f} laps in {TURNING_STOP:g} s, clockwise) |",
        "",
        f"Cost of transport = positive motor work / (m g distance), m = {params.m.sum():g} kg, g = 9.81 m/s^2.",
        "",
    ]


def _differences(rows, ol) -> list[str]:
    lines = [
        "## Where we differ from the paper, and why",
        "",
        "The paper gives gains but not the controller's structure in full. The runs below vary "
        "the choices it leaves open, on the same plant and gait (closed loop, 20 s):",
        "",
        "| variant | v final | v overshoot | v settling | xi final | xi overshoot | xi settling | max u |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, r in rows:
        lines.append(f"| {label} | {r['v_final']:.3f} | {r['v_overshoot']:.1f} % | {r['v_settling']:.1f} s | "
                     f"{r['xi_final']:.3f} | {r['xi_overshoot']:.1f} % | {r['xi_settling']:.1f} s | {r['u_max']:.0f} |")
    base = rows[0][1]
    return lines + [
        "",
        f"* **Speed.** With omega = omega0 + C_v(v* - v) and no integral action, the speed loop is "
        f"a proportional loop around a gait that alone would go {ol['straight_mean_v']:.1f} m/s: it "
        f"settles {base['v_error']:+.1f} % off v* instead of on it, and the large initial error "
        f"(v = 0) drives omega high at once, so the speed rises fast with "
        f"{base['v_overshoot']:.0f} % overshoot rather than the paper's 30 %. The paper's "
        "Fig. 12 shape (30 % overshoot, settling in 5 s) needs a different structure: without the "
        "nominal frequency (omega0 = 0) or with integral action the final error and the "
        "overshoot change as the table shows. The paper does not say which it used.",
        f"* **Heading.** The paper's Kp3, Kd3 reach xi* ({base['xi_error']:+.3f} rad) with "
        f"{base['xi_overshoot']:.1f} % overshoot of the gait average and settle in "
        f"{base['xi_settling']:.1f} s (paper: about 15 %, 8 s). Read off the raw signal, which "
        f"is what a figure shows, the overshoot is {base['xi_overshoot_raw']:.0f} %: part of the "
        "paper's figure is likely the gait ripple on xi, which the paper does not separate.",
        "* **Derivative filtering and sampling** (T_f, h) change the figures little: the paper's "
        "Simulink model is continuous-time; ours samples at 10 ms, which the h = 0.005 s row "
        "shows to be converged to within the differences listed.",
    ]


def create_command_parser(parser):
    """``report``: the paper's figures and figures of merit from runs of system.ssp."""
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--out", default="build/report", help="output folder (default build/report)")
    parser.add_argument("--frames", type=positive_int, default=100, help="frames of snake.gif (default 100)")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    ensure_built(args.ssp)
    files = build_report(args.ssp, args.out, frames=args.frames)
    print(f"wrote {len(files)} files; open {files[0]}")
