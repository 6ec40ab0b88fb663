"""The report's "Beyond the paper" section: the ground scenarios of system.ssp (Coulomb
friction at the link centres and distributed along the links, stiction, a friction patch, a
peg field, a slope) and a sweep of the mean speed against the peg spacing.

Every number comes from runs of system.ssp through the FMUs; the runs are kept in
``data/<set>.csv`` and the sweep in ``data/peg_spacing.csv``.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from cosim import metrics
from cosim.master import simulate
from cosim.results import read_csv
from cosim.system import as_system
from experiments.sets import PARAMETER_SETS
from plant_fmu.snake_plant.ground import lattice
from snake_system.body import snake_parameters
from snake_system.plots import body

from .plots import animation, pyplot, save_figure, write_table
from .sweep import run_sweep

SPACINGS = (1.5, 2.0, 2.5, 3.0, 4.0)     # m, rows at y = +-s/2, +-3s/2 (the peg_field layout)
#: Gauss-Legendre points of the Coulomb law compared on coulomb_gait (1: at the link centres)
COULOMB_POINTS = (1, 8, 16)


def dry_friction_figures(r, mass) -> dict:
    """Speed over the last 10 s, heading drift (the mean heading over the last 10 s; the gait
    starts along x) and cost of transport over the last 10 s of an open-loop gait run."""
    t = r["time"]
    cot, _, _ = metrics.cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"],
                                          mass=mass, t_from=t[-1] - 10.0)
    return {"v": late_mean(r, "plant.v", 10.0), "drift": late_mean(r, "plant.xi", 10.0), "cot": cot}


def figure_dry_friction(runs, out):
    """coulomb_gait with the Coulomb law at the link centres and distributed along the links:
    the centre of mass's path (its sideways drift is centimetres over metres: y is drawn
    exaggerated) and the heading."""
    plt = pyplot()
    fig, (path, heading) = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained",
                                        gridspec_kw={"width_ratios": [1.6, 1.0]})
    columns = {"time": next(iter(runs.values()))["time"]}
    for q, r in runs.items():
        label = "at the link centres" if q == 1 else f"distributed, {q} Gauss points"
        path.plot(r["plant.w_x"], r["plant.w_y"], lw=1.2, label=label)
        heading.plot(r["time"], r["plant.xi"], lw=1.2, label=label)
        columns[f"w_x_q{q}"], columns[f"w_y_q{q}"], columns[f"xi_q{q}"] = r["plant.w_x"], r["plant.w_y"], r["plant.xi"]
    path.set(xlabel="x [m]", ylabel="y [m]", title="coulomb_gait: centre of mass (y exaggerated)")
    heading.set(xlabel="t [s]", ylabel="heading xi [rad]", title="heading")
    for ax in (path, heading):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    write_table(out / "data" / "dry_friction.csv", columns)
    return save_figure(fig, out / "beyond_dry_friction.png")


def downhill(r):
    """The centre of mass's displacement from its start along slope_rest's fall line, +x [m]."""
    return r["plant.w_x"] - r["plant.w_x"][0]


def figure_stiction(rest, creep, gaits, out):
    """slope_rest with the stick-slip law and with the regularised Coulomb law (friction_law
    = 1): the displacement downhill; and the gait on coulomb_gait's ground with and without
    stiction: the centre of mass's path."""
    plt = pyplot()
    fig, (hold, path) = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained")
    for r, label in ((creep, "Coulomb, regularised (creeps)"), (rest, "stick-slip (held)")):
        hold.plot(r["time"], 1e3 * downhill(r), lw=1.2, label=label)
    hold.set(xlabel="t [s]", ylabel="downhill displacement [mm]",
             title="slope_rest: at rest on a 5 deg slope")
    for name, r in gaits.items():
        path.plot(r["plant.w_x"], r["plant.w_y"], lw=1.2, label=name)
    path.set(xlabel="x [m]", ylabel="y [m]", title="the paper's gait on dry ground (y exaggerated)")
    for ax in (hold, path):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    write_table(out / "data" / "stiction.csv", {"time": rest["time"], "held_m": downhill(rest),
                                                 "creep_m": downhill(creep)})
    return save_figure(fig, out / "beyond_stiction.png")


def figure_slope(slope, level, out):
    """slope_traverse against the closed loop on level ground: the path (one scale) and the
    speed with the gait frequency the speed loop asks for."""
    plt = pyplot()
    fig, (path, speed) = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained")
    for r, label in ((level, "level ground (closed_loop)"), (slope, "5 deg slope, downhill -y")):
        path.plot(r["plant.w_x"], r["plant.w_y"], lw=1.2, label=label)
        line, = speed.plot(r["time"], r["plant.v"], lw=1.0, label=f"v, {label}")
        speed.plot(r["time"], r["controller.omega"] / 5.0, ls=":", color=line.get_color(),
                   label=f"omega / 5, {label}")
    path.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title="centre of mass")
    speed.set(xlabel="t [s]", ylabel="v [m/s], omega / 5 [rad/s]", title="speed and gait frequency",
              ylim=(0.0, 2.5))
    for ax in (path, speed):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    write_table(out / "data" / "slope.csv", {"time": slope["time"], "w_x": slope["plant.w_x"],
                                              "w_y": slope["plant.w_y"], "v": slope["plant.v"],
                                              "omega": slope["controller.omega"]})
    return save_figure(fig, out / "beyond_slope.png")


def scenario_pegs(values: dict) -> list:
    """(x, y, r) of the lattice a parameter set declares."""
    get = lambda key: float(values.get(f"plant.lattice_{key}", 0.0))
    return lattice(get("spacing"), get("x_min"), get("x_max"), get("y_min"), get("y_max"), get("r"))


def late_mean(r, key, seconds):
    """Mean of column ``key`` over the last ``seconds`` of the run."""
    return metrics.mean_over(r["time"], r[key], last=seconds)


def spacing_variant(spacing):
    """The lattice values of a peg-field variant of spacing ``spacing`` (three rows around y = 0)."""
    return {"plant.lattice_spacing": spacing, "plant.lattice_y_min": -1.5 * spacing,
            "plant.lattice_y_max": 1.5 * spacing}


def peg_spacing_sweep(ssp, spacings=SPACINGS, workers=None):
    """Mean speed over the last 5 s of the peg field for each spacing (rows: spacing, mean_v,
    status)."""
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_sweep(ssp, [spacing_variant(s) for s in spacings], tmp, base_set="peg_field",
                         workers=workers, progress=False)
        contacts = [_max_contacts(Path(tmp) / "variants" / f"{r['id']}.csv") for r in rows]
    return [(s, r.get("mean_v", float("nan")), r["status"], c)
            for s, r, c in zip(spacings, rows, contacts)]


def _max_contacts(csv) -> int:
    return int(read_csv(csv)["plant.contact_count"].max()) if csv.exists() else 0


def figure_patch(patch, plain, out, values):
    """The figure of the run crossing onto the friction patch, against the plain ground."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    x0 = values["plant.patch_x_min[1]"]
    ax[0].axvspan(x0, max(patch["plant.w_x"].max(), plain["plant.w_x"].max()) + 2, color="tab:olive",
                  alpha=0.25, label=f"patch: c_t = {values['plant.patch_c_t[1]']:g}, "
                                    f"c_n = {values['plant.patch_c_n[1]']:g}")
    ax[0].plot(plain["plant.w_x"], plain["plant.w_y"], "k--", lw=1, label="paper's ground")
    ax[0].plot(patch["plant.w_x"], patch["plant.w_y"], "k-", lw=1, label="friction_patch")
    for k in np.linspace(0, len(patch) - 1, 6).astype(int):
        ex, ey = body(patch, k)
        ax[0].plot(ex, ey, "-", lw=2.5)
    ax[0].set(title="friction_patch: the closed loop crosses onto other ground", xlabel="x [m]",
              ylabel="y [m]")
    ax[0].axis("equal")
    ax[0].legend(fontsize=8)
    t = patch["time"]
    ax[1].plot(t, metrics.phase_average(t, patch["plant.v"], patch["controller.omega"]),
               label="v, gait-cycle average (patch)")
    ax[1].plot(t, metrics.phase_average(t, plain["plant.v"], plain["controller.omega"]),
               "--", label="v, gait-cycle average (paper's ground)")
    ax[1].plot(t, patch["controller.omega"] / 3.0, label="omega / 3 (patch)")
    crossed = t[np.argmax(patch["plant.w_x"] > x0)]
    ax[1].axvline(crossed, color="tab:olive", label=f"onto the patch, t = {crossed:.1f} s")
    ax[1].axhline(values["v_ref"], color="k", ls=":", label="v*")
    ax[1].set(title="the speed loop answers the new ground", xlabel="t [s]")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    return save_figure(fig, out / "beyond_patch.png"), crossed


def figure_pegs(r, out, pegs, free):
    """The figure of the snake among the pegs, against free ground."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(11, 4), layout="constrained")
    for x, y, radius in pegs:
        ax.add_patch(plt.Circle((x, y), radius, color="tab:brown", alpha=0.8))
    for k in np.linspace(0, len(r) - 1, 5).astype(int):
        ex, ey = body(r, k)
        ax.plot(ex, ey, "-", lw=2.5, label=f"t = {r['time'][k]:.0f} s")
    ax.plot(r["plant.w_x"], r["plant.w_y"], "k-", lw=1, label="centre of mass")
    ax.plot(free["plant.w_x"], free["plant.w_y"], "k+", ms=8, label="open space (no pegs)")
    ax.set(title="peg_field: the paper's gait on isotropic ground among pegs", xlabel="x [m]",
           ylabel="y [m]", xlim=(-10, 10), ylim=(-4, 4))
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))   # beside the field
    ax.grid(alpha=0.3)
    return save_figure(fig, out / "beyond_pegs.png")


def figure_spacing(rows, free_v, out):
    """Speed against peg spacing."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    s = [r[0] for r in rows]
    ax.plot(s, [r[1] for r in rows], "o-", label="among pegs")
    ax.axhline(free_v, color="k", ls="--", label="open space")
    ax.set(title="mean speed (last 5 s) against peg spacing", xlabel="spacing [m]",
           ylabel="mean v [m/s]")
    ax.grid(alpha=0.3)
    ax.legend()
    write_table(out / "data" / "peg_spacing.csv", {"spacing": s, "mean_v": [r[1] for r in rows]})
    return save_figure(fig, out / "beyond_spacing.png")


def beyond_the_paper(ssp, out, frames=100, spacings=SPACINGS):
    """Run the ground scenarios, write the figures and return (files, markdown section)."""
    sets = PARAMETER_SETS
    runs = {}
    for name in ("coulomb_gait", "friction_patch", "peg_field", "straight_gait", "closed_loop",
                 "slope_traverse", "stick_slip_gait", "slope_rest"):
        runs[name] = simulate(ssp, name, output=out / "data" / f"{name}.csv")
    runs["slope_rest_coulomb"] = simulate(ssp, "slope_rest", start_values={"plant.friction_law": 1})
    dry = {q: runs["coulomb_gait"] if q == 1 else
           simulate(ssp, "coulomb_gait", start_values={"plant.coulomb_points": q}) for q in COULOMB_POINTS}
    mass = float(snake_parameters(as_system(ssp), "coulomb_gait").m.sum())
    dry_rows = {q: dry_friction_figures(r, mass) for q, r in dry.items()}
    stick_rows = {name: gait_row(runs[name], mass) for name in ("coulomb_gait", "stick_slip_gait")}
    free = simulate(ssp, "peg_field", start_values={"plant.lattice_spacing": 0.0})
    pegs = scenario_pegs(sets["peg_field"])
    png_patch, crossed = figure_patch(runs["friction_patch"], runs["closed_loop"], out,
                                      sets["friction_patch"])
    files = [png_patch, figure_pegs(runs["peg_field"], out, pegs, free), figure_dry_friction(dry, out),
             figure_slope(runs["slope_traverse"], runs["closed_loop"], out),
             figure_stiction(runs["slope_rest"], runs["slope_rest_coulomb"],
                             {name: runs[name] for name in stick_rows}, out)]
    files.append(animation(runs["peg_field"], out, frames=frames, name="pegs.gif",
                                  label="peg field", pegs=pegs))
    sweep = peg_spacing_sweep(ssp, spacings)
    free_v = late_mean(free, "plant.v", 5.0)
    files.append(figure_spacing(sweep, free_v, out))
    return files, render(runs, free, sweep, crossed, dry_rows) + render_stiction(runs, stick_rows)


def gait_row(r, mass) -> dict:
    """dry_friction_figures of a gait run and the plant's steps taken and rejected per second."""
    taken, rejected = metrics.plant_steps_per_second(r["time"], r["plant.steps_taken"],
                                                     r["plant.steps_rejected"])
    return {**dry_friction_figures(r, mass), "taken": taken, "rejected": rejected}


def render_stiction(runs, rows) -> str:
    """The Markdown of the stiction subsection."""
    rest, creep = runs["slope_rest"], runs["slope_rest_coulomb"]
    seconds = rest["time"][-1] - rest["time"][0]
    lines = [
        "", "### Stiction", "",
        "The stick-slip laws (`friction_law` = 3, 4; Karnopp's model, plant_fmu/snake_plant/"
        "stiction.py) hold a link's slip below `v_stick` with whatever force keeps it, up to the "
        "breakaway force mu_s m g, found for all links at once from eq. (4)-(5); beyond the band "
        "the kinetic law with the exact sign. `slope_rest`: the snake at rest on a 5 deg slope "
        f"along its axis (mu_t = 0.1, mu_s_t = 0.15): it moves {np.abs(downhill(rest)).max():.1e} m "
        f"in {seconds:.0f} s; the regularised Coulomb law on the same ground creeps "
        f"{downhill(creep)[-1]:.3f} m downhill ({1e3 * downhill(creep)[-1] / seconds:.1f} mm/s).", "",
        "![stiction](beyond_stiction.png)", "",
        "| ground (the paper's open-loop gait, last 10 s of 20) | mean v [m/s] | heading drift, mean xi "
        "[rad] | cost of transport | plant steps / rejected per s |", "|---|---|---|---|---|",
        *[f"| `{name}` | {m['v']:.4f} | {m['drift']:+.4f} | {m['cot']:.3f} | {m['taken']:.0f} / "
          f"{m['rejected']:.0f} |" for name, m in rows.items()], "",
    ]
    return "\n".join(lines)


def render(runs, free, sweep, crossed, dry_rows) -> str:
    """The Markdown of the report's section beyond the paper."""
    c, s = runs["coulomb_gait"], runs["straight_gait"]
    p, cl, pf = runs["friction_patch"], runs["closed_loop"], runs["peg_field"]
    lines = [
        "", "## Beyond the paper: dry friction, other ground, pegs, a slope", "",
        "The plant's ground law (plant_fmu/snake_plant/ground.py) adds anisotropic Coulomb friction "
        "(smooth sign tanh(v / v_eps)), rectangular patches of other ground and circular pegs with a "
        "penalty contact. The paper's ground is the default; its runs are unchanged bit for bit.", "",
        "| scenario | what | measured |", "|---|---|---|",
        f"| `coulomb_gait` | the paper's open-loop gait, Coulomb mu_t = 0.1, mu_n = 0.5 | mean v "
        f"{late_mean(c, 'plant.v', 10):.3f} m/s over the last 10 s (viscous ground: "
        f"{late_mean(s, 'plant.v', 10):.3f}); CoM at x = {c['plant.w_x'][-1]:.2f} m after 20 s |",
        f"| `friction_patch` | closed loop onto c_t = 0.4, c_n = 4 at x = 6 m | crosses at "
        f"t = {crossed:.1f} s; mean omega, last 5 s {late_mean(p, 'controller.omega', 5):.2f} rad/s "
        f"(paper's ground {late_mean(cl, 'controller.omega', 5):.2f}); mean v "
        f"{late_mean(p, 'plant.v', 5):.3f} m/s (v* = 1) |",
        f"| `peg_field`, open space | isotropic ground c_t = c_n = 1, no pegs | mean v "
        f"{late_mean(free, 'plant.v', 5):.2e} m/s, CoM moved {np.hypot(free['plant.w_x'][-1], free['plant.w_y'][-1]):.1e} m |",
        f"| `peg_field` | the same among a 2 m lattice of pegs | mean v {late_mean(pf, 'plant.v', 5):+.3f} m/s, "
        f"CoM at ({pf['plant.w_x'][-1]:+.2f}, {pf['plant.w_y'][-1]:+.2f}) m, up to "
        f"{int(pf['plant.contact_count'].max())} contacts at once, peak contact force "
        f"{np.hypot(pf['plant.contact_force_x'], pf['plant.contact_force_y']).max():.0f} N |",
        "",
        "![friction patch](beyond_patch.png)", "", "![pegs](beyond_pegs.png) ![pegs](pegs.gif)", "",
        "![spacing](beyond_spacing.png)", "",
        "| peg spacing [m] | mean v, last 5 s [m/s] | most contacts at once |", "|---|---|---|",
        *[f"| {sp:g} | {v:+.4f} | {c} |" + ("" if status == "ok" else f" ({status})")
          for sp, v, status, c in sweep],
        "", _reading(sweep), "",
        "### Coulomb friction along the link", "",
        "At the link centres (`coulomb_points` = 1, Liljebäck's model) a link turning about its centre "
        "feels no dry-friction torque; distributed along the link (Gauss-Legendre points over "
        "s in [-l, l], plant_fmu/snake_plant/ground.py) it does. The paper's open-loop gait on the "
        "`coulomb_gait` ground, last 10 s of 20:", "",
        "![dry friction](beyond_dry_friction.png)", "",
        "| Coulomb law | mean v [m/s] | heading drift, mean xi [rad] | cost of transport |", "|---|---|---|---|",
        *[f"| {'at the link centres' if q == 1 else f'distributed, {q} points'} | {m['v']:.4f} | "
          f"{m['drift']:+.4f} | {m['cot']:.3f} |" for q, m in dry_rows.items()], "",
        "### A sloped plane", "",
        "`slope_traverse`: the closed loop across a 5 deg slope whose downhill points to -y (gravity's "
        f"pull m g sin(sigma) on every link). Mean speed over the last 5 s "
        f"{late_mean(runs['slope_traverse'], 'plant.v', 5):.3f} m/s (level ground "
        f"{late_mean(cl, 'plant.v', 5):.3f}) with a gait frequency of "
        f"{late_mean(runs['slope_traverse'], 'controller.omega', 5):.2f} rad/s "
        f"({late_mean(cl, 'controller.omega', 5):.2f}); the heading loop holds xi, but the course "
        "runs downhill of it (docs/beyond.md).", "",
        "![slope](beyond_slope.png)", "",
    ]
    return "\n".join(lines)


def _reading(sweep) -> str:
    touching = [(sp, v) for sp, v, status, c in sweep if status == "ok" and c > 0]
    untouched = [sp for sp, _, status, c in sweep if status == "ok" and c == 0]
    text = ("On isotropic ground the centre of mass does not move at all in open space (eq. 5: "
            "M w_ddot = -c M w_dot), as the literature expects. ")
    if touching:
        best = max(touching, key=lambda item: item[1])
        worst = min(touching, key=lambda item: item[1])
        text += (f"Where the body touches pegs (spacing {', '.join(f'{sp:g}' for sp, _ in touching)} m) "
                 f"it moves, but little and not always forward: from {worst[1]:+.3f} m/s (spacing "
                 f"{worst[0]:g} m) to {best[1]:+.3f} m/s (spacing {best[0]:g} m). ")
    if untouched:
        text += (f"At spacing {', '.join(f'{sp:g}' for sp in untouched)} m the pegs are out of the "
                 "body's reach and it stays in place as in open space. ")
    return text + ("The literature's steady forward obstacle-aided locomotion needs the bends to "
                   "meet pegs on their rear side; the paper's open-loop gait, not phased to a fixed "
                   "lattice, does that only by chance. That is what we measure; a contact-aware gait "
                   "would be the next step.")
