"""The report's "Path following" section: path_following.ssp (plant, LOS guidance, controller)
on its three paths, its figures of merit, and a sweep of the look-ahead distance Delta."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from cosim import metrics
from cosim.master import simulate
from cosim.plots import body
from ssp import wiring

from .plots import pyplot, save_figure, write_table

SETS = ("line", "zigzag", "circle")
LOOKAHEADS = (1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
BAND = 0.2          # m: "on the path"


def arrival(t, e, band=BAND):
    """(first time |e| < band, time from which |e| stays < band; None where it never does)."""
    inside = np.abs(e) < band
    first = float(t[np.argmax(inside)]) if inside.any() else None
    outside = np.flatnonzero(~inside)
    stays = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < len(t) else (
        float(t[0]) if not outside.size else None)
    return first, stays


def overshoot(e):
    """Largest excursion to the other side of the path after the first crossing [m]."""
    sign = np.sign(e[0])
    crossed = np.flatnonzero(np.sign(e) == -sign)
    return 0.0 if not crossed.size else float(np.max(-sign * e[crossed[0]:]))


def corner_errors(r, points, window=5.0):
    """Largest |e| within +-window m of path length around each interior waypoint."""
    lengths = np.cumsum([math.dist(a, b) for a, b in zip(points[:-1], points[1:])])
    along, e = r["guidance.along_track"], r["guidance.cross_track_error"]
    return [float(np.abs(e[np.abs(along - L) < window]).max()) for L in lengths[:-1]]


def figures_of_merit(runs) -> dict:
    """Arrival, overshoot, steady RMS and corner errors of the path-following runs."""
    line, circle, zigzag = runs["line"], runs["circle"], runs["zigzag"]
    t, e = line["time"], line["guidance.cross_track_error"]
    first, stays = arrival(t, e)
    zig = wiring.PATH_SETS["zigzag"]
    points = [(zig[f"guidance.wp_x[{k}]"], zig[f"guidance.wp_y[{k}]"])
              for k in range(1, zig["guidance.wp_count"] + 1)]
    tc, ec = circle["time"], circle["guidance.cross_track_error"]
    return {"line_first": first, "line_stays": stays, "line_overshoot": overshoot(e),
            "line_rms": metrics.rms_over(t, e, since=50.0),
            "circle_rms": metrics.rms_over(tc, ec, since=40.0),
            "circle_max": float(np.abs(ec[tc >= 40.0]).max()),
            "corners": corner_errors(zigzag, points)}


def lookahead_sweep(ssp, lookaheads=LOOKAHEADS):
    """[(Delta, first time within 0.2 m, overshoot, steady RMS)] on the line."""
    rows = []
    for delta in lookaheads:
        r = simulate(ssp, "line", start_values={"guidance.lookahead": delta})
        t, e = r["time"], r["guidance.cross_track_error"]
        first, _ = arrival(t, e)
        rows.append((delta, first, overshoot(e), metrics.rms_over(t, e, since=50.0)))
    return rows


def figure_paths(runs, out):
    """The paths and the snake's centre of mass on each: each panel shows the region the snake
    covered (a 5 m margin), at one scale in x and y, and the panels share one height, so
    their widths follow their regions' shapes."""
    plt = pyplot()
    boxes = {name: _region(runs[name]) for name in SETS}
    ratios = [(x1 - x0) / (y1 - y0) for x0, x1, y0, y1 in boxes.values()]
    height = 4.2
    fig, axes = plt.subplots(1, 3, figsize=(min(18.0, 1.0 + height * sum(ratios)), height + 0.8),
                             gridspec_kw={"width_ratios": ratios}, layout="constrained")
    for ax, name, ratio in zip(axes, SETS, ratios):
        r, values = runs[name], wiring.PATH_SETS[name]
        if values.get("guidance.path_type", 0) == 1:
            c = (values["guidance.circle_x"], values["guidance.circle_y"])
            ax.add_patch(plt.Circle(c, values["guidance.circle_radius"], fill=False, ls="--",
                                    color="tab:red", label="path"))
        else:
            n = values["guidance.wp_count"]
            xs = [values[f"guidance.wp_x[{k}]"] for k in range(1, n + 1)]
            ys = [values[f"guidance.wp_y[{k}]"] for k in range(1, n + 1)]
            ax.plot(xs, ys, "o--", color="tab:red", label="path")
        ax.plot(r["plant.w_x"], r["plant.w_y"], "k-", lw=1, label="centre of mass")
        for k in np.linspace(0, len(r) - 1, 6).astype(int):
            ex, ey = body(r, k)
            ax.plot(ex, ey, "-", lw=2)
        x0, x1, y0, y1 = boxes[name]
        title = textwrap.fill(f"{name}: {wiring.PATH_DESCRIPTIONS[name]}", width=max(24, int(40 * ratio)))
        ax.set(xlabel="x [m]", ylabel="y [m]", xlim=(x0, x1), ylim=(y0, y1), aspect="equal")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    return save_figure(fig, out / "pf_paths.png")


def _region(r, margin=5.0):
    """(x0, x1, y0, y1) of the snake's centre of mass over a run, with ``margin`` [m]."""
    x, y = r["plant.w_x"], r["plant.w_y"]
    return x.min() - margin, x.max() + margin, y.min() - margin, y.max() + margin


def figure_signals(runs, out):
    """Cross-track error and heading along time on each path."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    columns = {"time": runs["line"]["time"]}
    for name in SETS:
        r = runs[name]
        ax[0].plot(r["time"], r["guidance.cross_track_error"], label=name)
        line, = ax[1].plot(r["time"], r["plant.xi"], lw=1, label=f"xi, {name}")
        ax[1].plot(r["time"], r["guidance.xi_ref"], ls=":", color=line.get_color(), label=f"xi_ref, {name}")
        columns[f"e_{name}"] = r["guidance.cross_track_error"]
        columns[f"xi_{name}"] = r["plant.xi"]
        columns[f"xi_ref_{name}"] = r["guidance.xi_ref"]
    ax[0].axhspan(-BAND, BAND, color="tab:green", alpha=0.15, label="|e| < 0.2 m")
    ax[0].set(ylabel="cross-track error e [m]", title="path following: e(t), and xi with xi_ref")
    ax[1].set(xlabel="t [s]", ylabel="heading [rad]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=3)
    write_table(out / "data" / "pf_signals.csv", columns)
    return save_figure(fig, out / "pf_signals.png")


def figure_sweep(rows, out):
    """Cross-track error against the look-ahead distance."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    d = [r[0] for r in rows]
    ax.plot(d, [np.nan if r[1] is None else r[1] for r in rows], "o-", label="time to |e| < 0.2 m [s]")
    ax2 = ax.twinx()
    ax2.plot(d, [r[2] for r in rows], "s--", color="tab:red", label="overshoot [m]")
    ax.set(xscale="log", xlabel="look-ahead Delta [m]", ylabel="time [s]", title="line: Delta sweep")
    ax2.set_ylabel("overshoot [m]")
    ax.grid(alpha=0.3)
    ax.legend(handles=ax.get_lines() + ax2.get_lines(), loc="upper center", bbox_to_anchor=(0.5, -0.16),
              ncol=2, fontsize=8)                # below the axes: the curves fill them
    write_table(out / "data" / "pf_lookahead.csv",
                {"lookahead": d, "time_to_band": [np.nan if r[1] is None else r[1] for r in rows],
                 "overshoot": [r[2] for r in rows], "rms": [r[3] for r in rows]})
    return save_figure(fig, out / "pf_lookahead.png")


def path_following_section(ssp, out, lookaheads=LOOKAHEADS):
    """Run the three paths and the sweep; write the figures; return (files, markdown)."""
    out = Path(out)
    runs = {name: simulate(ssp, name, output=out / "data" / f"pf_{name}.csv") for name in SETS}
    m = figures_of_merit(runs)
    rows = lookahead_sweep(ssp, lookaheads)
    files = [figure_paths(runs, out), figure_signals(runs, out), figure_sweep(rows, out)]
    return files, render(m, rows)


def _s(x):
    return "never" if x is None else f"{x:.1f} s"


def render(m, rows) -> str:
    """The Markdown of the report's path-following section."""
    corners = ", ".join(f"{c:.2f}" for c in m["corners"])
    lines = [
        "", "## Path following (path_following.ssp)", "",
        "Three components: the plant, the line-of-sight guidance SnakeGuidance.fmu "
        "(xi_ref = gamma_p - arctan(e / Delta), continuous next to the snake's own xi) and the "
        "controller with its set-points from the guidance (reference_source = 1; the paper's C_xi, "
        "PD on the heading, is the heading law). Look-ahead Delta = 5 m, speed 1 m/s.", "",
        "![paths](pf_paths.png)", "", "![signals](pf_signals.png)", "",
        "| figure of merit | measured |", "|---|---|",
        f"| line, 2 m off, 45 deg off: first within 0.2 m | {_s(m['line_first'])} |",
        f"| line: within 0.2 m for good from | {_s(m['line_stays'])} |",
        f"| line: overshoot past the path | {m['line_overshoot']:.2f} m |",
        f"| line: steady RMS cross-track error (t >= 50 s) | {m['line_rms']:.3f} m |",
        f"| circle R = 10 m: steady RMS / max cross-track error (t >= 40 s) | {m['circle_rms']:.2f} m / {m['circle_max']:.2f} m |",
        f"| zig-zag: largest error within 5 m of each corner | {corners} m |",
        "", "Look-ahead sweep on the line (trade-off between convergence speed and overshoot):", "",
        "![sweep](pf_lookahead.png)", "",
        "| Delta [m] | first within 0.2 m | overshoot [m] | steady RMS [m] |", "|---|---|---|---|",
        *[f"| {d:g} | {_s(first)} | {ov:.2f} | {rms:.3f} |" for d, first, ov, rms in rows], "",
    ]
    return "\n".join(lines)
