"""The report's "Path following" section: path_following.ssp (plant, guidance, controller) on
its paths, each with the best law (integral LOS with the curvature feed-forward, filleted
corners) and with plain LOS side by side; the figures of merit against its targets;
sweeps of the look-ahead distance Delta and the ILOS gain sigma."""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim import metrics
from cosim.master import simulate
from experiments.paths import PATH_SETS
from guidance_fmu.snake_guidance.los import Polyline

from .plots import pyplot, save_figure, viewer_link, write_table

#: (path, the best law's set, plain LOS's set)
PATHS = (("line", "line", "line_los"), ("zigzag", "zigzag", "zigzag_los"),
         ("circle", "circle", "circle_los"), ("line across 5 deg", "line_slope", "line_slope_los"))
SETS = tuple(name for _, best, plain in PATHS for name in (best, plain))
LOOKAHEADS = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0)
SIGMAS = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
BAND = 0.2          # m: "on the path"
#: s: the steady part of a run: t >= 40 s on the circle , t >= 50 s elsewhere (the
#: integral's slowest part, removing the slope's offset, takes 30 s at sigma = 0.3 m/s)
STEADY_FROM = {"circle": 40.0, "circle_los": 40.0}
STEADY_ELSEWHERE = 50.0
CORNER_MARGIN = 5.0  # m of path before and after a corner that count as "near" it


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


def gait_averaged_error(r):
    """The cross-track error averaged over each gait period (metrics.phase_average): the body's
    ripple removed, the tracking error left; NaN within half a period of the ends."""
    return metrics.phase_average(r["time"], r["guidance.cross_track_error"], r["controller.omega"])


def steady_from(name) -> float:
    """When the set ``name``'s steady part starts [s]."""
    return STEADY_FROM.get(name, STEADY_ELSEWHERE)


def steady_offset(r, since):
    """The largest |gait-averaged cross-track error| from ``since`` on [m]."""
    averaged = gait_averaged_error(r)
    keep = (r["time"] >= since) & np.isfinite(averaged)
    return float(np.abs(averaged[keep]).max())


def polyline_of(values) -> Polyline:
    """The guidance's path of a polyline set, as the guidance builds it."""
    n = int(values["guidance.wp_count"])
    points = tuple((values[f"guidance.wp_x[{k}]"], values[f"guidance.wp_y[{k}]"]) for k in range(1, n + 1))
    return Polyline(points, bool(values.get("guidance.closed", False)),
                    float(values.get("guidance.corner_radius", 0.0)))


def corner_windows(path: Polyline, margin=CORNER_MARGIN):
    """[(from, to)] path length near each corner: its arc (a filleted corner) or its waypoint (a
    sharp one), widened by ``margin`` on both sides."""
    windows, along = [], 0.0
    for k, piece in enumerate(path.pieces):
        if piece.curvature != 0.0:
            windows.append((along - margin, along + piece.length + margin))
        elif piece.sharp and k > 0:
            windows.append((along - margin, along + margin))
        along += piece.length
    return windows


def corner_errors(r, path: Polyline, margin=CORNER_MARGIN):
    """Largest |e| near each corner the snake reached."""
    along, e = r["guidance.along_track"], np.abs(r["guidance.cross_track_error"])
    return [float(e[(along >= a) & (along <= b)].max()) for a, b in corner_windows(path, margin)
            if along.max() >= b]


def measure(r, values, since=STEADY_ELSEWHERE) -> dict:
    """The figures of merit of one run: arrival and stay within 0.2 m, overshoot, steady RMS and
    gait-averaged offset (from ``since``), and on a polyline of more than one segment the
    errors near its corners."""
    t, e = r["time"], r["guidance.cross_track_error"]
    first, stays = arrival(t, e)
    out = {"first": first, "stays": stays, "overshoot": overshoot(e),
           "rms": metrics.rms_over(t, e, since=since), "offset": steady_offset(r, since)}
    if values.get("guidance.path_type", 0) == 0 and values["guidance.wp_count"] > 2:
        corners = corner_errors(r, polyline_of(values))
        out["corners"], out["corner_max"] = corners, max(corners)
    return out


@dataclass(frozen=True)
class Target:
    """A figure of merit of a set, and its bound: a number, or another set's same figure."""
    case: str
    figure: str
    set: str
    key: str
    bound: float | str

    def bound_value(self, measured) -> float:
        """The bound as a number (another set's figure looked up in ``measured``)."""
        return measured[self.bound][self.key] if isinstance(self.bound, str) else self.bound

    def met(self, measured) -> bool:
        """Whether the set's figure in ``measured`` ({set: figures}) is within the bound."""
        value = measured[self.set][self.key]
        return value is not None and operator.le(value, self.bound_value(measured))


#: the guidance's targets (the tests assert them: tests/cosim/test_path_following.py)
TARGETS = (
    Target("circle, R = 10 m", "steady RMS cross-track error, t >= 40 s [m]", "circle", "rms", 0.12),
    Target("circle, R = 10 m", "gait-averaged steady offset [m]", "circle", "offset", 0.05),
    Target("zig-zag, 10 m fillets", "largest error near a corner [m]", "zigzag", "corner_max", 0.5),
    Target("line 2 m off", "first time within 0.2 m [s]", "line", "first", "line_los"),
    Target("line 2 m off", "within 0.2 m for good from [s]", "line", "stays", "line_los"),
    Target("line 2 m off", "gait-averaged steady offset [m]", "line", "offset", 0.02),
    Target("line across a 5 deg slope", "gait-averaged steady offset [m]", "line_slope", "offset", 0.05),
)


def run_sets(ssp, out=None, sets=SETS):
    """{set: result} (each written to out/data/pf_<set>.csv with ``out``)."""
    return {name: simulate(ssp, name, output=None if out is None else Path(out) / "data" / f"pf_{name}.csv")
            for name in sets}


def measure_sets(runs) -> dict:
    """{set: figures of merit} of {set: result}."""
    return {name: measure(r, PATH_SETS[name], steady_from(name)) for name, r in runs.items()}


def lookahead_sweep(ssp, lookaheads=LOOKAHEADS):
    """[(Delta, law set, figures on the line, gait-averaged offset on the circle)]."""
    rows = []
    for delta in lookaheads:
        for line, circle in (("line", "circle"), ("line_los", "circle_los")):
            change = {"guidance.lookahead": delta}
            r = simulate(ssp, line, start_values=change)
            c = simulate(ssp, circle, start_values=change)
            rows.append((delta, line, measure(r, PATH_SETS[line]),
                         steady_offset(c, steady_from(circle))))
    return rows


def sigma_sweep(ssp, sigmas=SIGMAS):
    """[(sigma, figures on the line, on the line across the slope, on the circle)] of the best
    law."""
    rows = []
    for sigma in sigmas:
        change = {"guidance.ilos_gain": sigma}
        rows.append((sigma, *(measure(simulate(ssp, name, start_values=change), PATH_SETS[name],
                                      steady_from(name)) for name in ("line", "line_slope", "circle"))))
    return rows


# ------------------------------------------------------------------ figures
def _path_xy(values, samples=400):
    """Points along a set's path, for drawing."""
    if values.get("guidance.path_type", 0) == 1:
        a = np.linspace(0.0, 2.0 * math.pi, samples)
        return (values["guidance.circle_x"] + values["guidance.circle_radius"] * np.cos(a),
                values["guidance.circle_y"] + values["guidance.circle_radius"] * np.sin(a))
    xs, ys = [], []
    for piece in polyline_of(values).pieces:
        s = np.linspace(0.0, piece.length, max(2, int(samples * piece.length / 100.0)))
        (ax, ay), (tx, ty) = piece.start, piece.tangent
        if piece.curvature == 0.0:
            xs += list(ax + s * tx)
            ys += list(ay + s * ty)
        else:
            (cx, cy), radius = piece.centre, 1.0 / abs(piece.curvature)
            angle = piece.start_angle + np.sign(piece.curvature) * s / radius
            xs += list(cx + radius * np.cos(angle))
            ys += list(cy + radius * np.sin(angle))
    return np.array(xs), np.array(ys)


def _region(runs, names, margin=4.0):
    """(x0, x1, y0, y1) of the snake's centre of mass over the runs, with ``margin`` [m]."""
    x = np.concatenate([runs[n]["plant.w_x"] for n in names])
    y = np.concatenate([runs[n]["plant.w_y"] for n in names])
    return x.min() - margin, x.max() + margin, y.min() - margin, y.max() + margin


def figure_paths(runs, out):
    """Each path with the centre of mass under both laws, at one scale in x and y: the wide
    zig-zag alone in the top row, the three compact paths below; each row's panels share its
    height, so the widths follow the regions' shapes."""
    plt = pyplot()
    rows = [PATHS[1:2], (PATHS[0], PATHS[2], PATHS[3])]
    boxes = [[_region(runs, (best, plain)) for _, best, plain in row] for row in rows]
    width = 15.0
    heights = [width / sum((x1 - x0) / (y1 - y0) for x0, x1, y0, y1 in row) for row in boxes]
    fig = plt.figure(figsize=(width, sum(heights) + 1.2), layout="constrained")
    subfigs = fig.subfigures(2, 1, height_ratios=heights)
    for subfig, row, row_boxes in zip(subfigs, rows, boxes):
        ratios = [(x1 - x0) / (y1 - y0) for x0, x1, y0, y1 in row_boxes]
        axes = np.atleast_1d(subfig.subplots(1, len(row), gridspec_kw={"width_ratios": ratios}))
        for ax, (label, best, plain), (x0, x1, y0, y1) in zip(axes, row, row_boxes):
            ax.plot(*_path_xy(PATH_SETS[best]), "--", color="tab:red", lw=1.2, label="path")
            radius = lambda name: PATH_SETS[name].get("guidance.corner_radius", 0.0)
            if radius(plain) != radius(best):        # plain LOS's path has its sharp corners
                ax.plot(*_path_xy(PATH_SETS[plain]), ":", color="tab:red", lw=0.8,
                        label="sharp corners (plain LOS)")
            ax.plot(runs[best]["plant.w_x"], runs[best]["plant.w_y"], "k-", lw=1.2,
                    label="integral LOS + feed-forward")
            ax.plot(runs[plain]["plant.w_x"], runs[plain]["plant.w_y"], "-", color="tab:blue",
                    lw=0.9, alpha=0.8, label="plain LOS")
            ax.set(xlabel="x [m]", ylabel="y [m]", xlim=(x0, x1), ylim=(y0, y1), aspect="equal")
            ax.set_title(label, fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
    return save_figure(fig, out / "pf_paths.png")


def figure_signals(runs, out):
    """Cross-track error and its gait average along time on each path, both laws."""
    plt = pyplot()
    fig, axes = plt.subplots(len(PATHS), 1, figsize=(10, 2.3 * len(PATHS)), sharex=True,
                             layout="constrained")
    columns = {"time": runs["line"]["time"]}
    for ax, (label, best, plain) in zip(axes, PATHS):
        for name, colour, law in ((plain, "tab:blue", "plain LOS"), (best, "k", "integral LOS + ff")):
            r = runs[name]
            ax.plot(r["time"], r["guidance.cross_track_error"], color=colour, lw=0.6, alpha=0.5)
            ax.plot(r["time"], gait_averaged_error(r), color=colour, lw=1.5, label=f"{law} (gait-averaged)")
            columns[f"e_{name}"] = r["guidance.cross_track_error"]
            columns[f"e_avg_{name}"] = gait_averaged_error(r)
        ax.axhspan(-BAND, BAND, color="tab:green", alpha=0.12)
        ax.set(ylabel="e [m]", title=label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    write_table(out / "data" / "pf_signals.csv", columns)
    return save_figure(fig, out / "pf_signals.png")


def _nan(x):
    return np.nan if x is None else x


def figure_sweeps(delta_rows, sigma_rows, out):
    """Left: the look-ahead Delta against the line's settling (within 0.2 m for good) and the
    circle's offset, for both laws. Right: the ILOS gain sigma against the line's settling and
    the offsets on the slope and the circle."""
    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained")
    twin = left.twinx()
    for line, style, law in (("line", "o-", "integral LOS + ff"), ("line_los", "s--", "plain LOS")):
        rows = [r for r in delta_rows if r[1] == line]
        d = [r[0] for r in rows]
        left.plot(d, [_nan(r[2]["stays"]) for r in rows], style, color="k", label=f"line settled [s], {law}")
        twin.plot(d, [r[3] for r in rows], style, color="tab:red", label=f"circle offset [m], {law}")
    left.set(xscale="log", xlabel="look-ahead Delta [m]", ylabel="line: within 0.2 m for good from [s]",
             title="Delta sweep")
    left.set_xticks(d, [f"{x:g}" for x in d])
    left.minorticks_off()
    twin.set_ylabel("circle: gait-averaged offset [m]", color="tab:red")
    left.legend(handles=left.get_lines() + twin.get_lines(), fontsize=7, loc="upper center")
    s = [r[0] for r in sigma_rows]
    right.plot(s, [_nan(r[1]["stays"]) for r in sigma_rows], "o-", color="k", label="line settled [s]")
    twin2 = right.twinx()
    twin2.plot(s, [r[2]["offset"] for r in sigma_rows], "s-", color="tab:orange", label="slope offset [m]")
    twin2.plot(s, [r[3]["offset"] for r in sigma_rows], "^-", color="tab:red", label="circle offset [m]")
    right.set(xlabel="ILOS gain sigma [m/s]", ylabel="line: within 0.2 m for good from [s]",
              title="sigma sweep (integral LOS + ff)")
    twin2.set_ylabel("gait-averaged offset [m]")
    right.legend(handles=right.get_lines() + twin2.get_lines(), fontsize=7, loc="upper center")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    write_table(out / "data" / "pf_lookahead.csv",
                {"lookahead": [r[0] for r in delta_rows],
                 "integral_los": [1.0 if r[1] == "line" else 0.0 for r in delta_rows],
                 "line_stays": [_nan(r[2]["stays"]) for r in delta_rows],
                 "line_first": [_nan(r[2]["first"]) for r in delta_rows],
                 "line_overshoot": [r[2]["overshoot"] for r in delta_rows],
                 "circle_offset": [r[3] for r in delta_rows]})
    write_table(out / "data" / "pf_sigma.csv",
                {"sigma": s, "line_stays": [_nan(r[1]["stays"]) for r in sigma_rows],
                 "slope_offset": [r[2]["offset"] for r in sigma_rows],
                 "circle_offset": [r[3]["offset"] for r in sigma_rows],
                 "circle_rms": [r[3]["rms"] for r in sigma_rows]})
    return save_figure(fig, out / "pf_sweeps.png")


def path_following_section(ssp, out, lookaheads=LOOKAHEADS, sigmas=SIGMAS):
    """Run the paths under both laws and the sweeps; write the figures; return (files,
    markdown)."""
    out = Path(out)
    runs = run_sets(ssp, out)
    measured = measure_sets(runs)
    delta_rows, sigma_rows = lookahead_sweep(ssp, lookaheads), sigma_sweep(ssp, sigmas)
    files = [figure_paths(runs, out), figure_signals(runs, out),
             figure_sweeps(delta_rows, sigma_rows, out)]
    page, link = viewer_link([(runs["zigzag"], "zigzag")], out / "path_zigzag.html", "the zigzag, best law")
    return files + [page], render(measured, delta_rows, sigma_rows) + link


# ------------------------------------------------------------------ text
def _s(x):
    return "never" if x is None else f"{x:.1f} s"


def _v(x, unit=" m"):
    return "never" if x is None else f"{x:.3f}{unit}"


def render(measured, delta_rows, sigma_rows) -> str:
    """The Markdown of the report's path-following section."""
    law_rows = []
    for label, best, plain in PATHS:
        for name, law in ((best, "integral LOS + ff"), (plain, "plain LOS")):
            m = measured[name]
            corners = ", ".join(f"{c:.2f}" for c in m.get("corners", [])) or "-"
            law_rows.append(f"| {label} | {law} (`{name}`) | {_s(m['first'])} | {_s(m['stays'])} | "
                            f"{m['overshoot']:.2f} | {m['rms']:.3f} | {m['offset']:.3f} | {corners} |")
    target_rows = []
    for target in TARGETS:
        bound = target.bound_value(measured)
        shown = (f"<= {target.bound} ({bound:.2f})" if isinstance(target.bound, str) else f"<= {bound:g}")
        target_rows.append(f"| {target.case} | {target.figure} | {shown} | "
                           f"{_v(measured[target.set][target.key], '')} | "
                           f"{'met' if target.met(measured) else '**not met**'} |")
    lines = [
        "", "## Path following (path_following.ssp)", "",
        "Three components: the plant, the guidance SnakeGuidance.fmu and the controller with its "
        "set-points from the guidance (reference_source = 1). Two laws side by side on each path: "
        "plain line-of-sight (xi_ref = gamma_p - arctan(e / Delta), the `*_los` sets) and the "
        "shipped sets' law, integral LOS (xi_ref = gamma_p - arctan((e + sigma y_int) / Delta), "
        "sigma = 0.3 m/s, integrating within 0.75 m of the path) with the controller's curvature "
        "feed-forward gamma_ff = -kappa / c (c = 1 / (12.16 m x 10 deg), the turning gait's) and, "
        "on the zig-zag, 10 m fillets at the corners. Look-ahead Delta = 5 m, speed 1 m/s. "
        "Gait-averaged: the cross-track error averaged over each gait period (the body's ripple "
        "removed). Steady: t >= 40 s on the circle, t >= 50 s elsewhere.", "",
        "![paths](pf_paths.png)", "", "![signals](pf_signals.png)", "",
        "| path | law (set) | first within 0.2 m | within 0.2 m for good from | overshoot [m] | "
        "steady RMS [m] | gait-averaged steady offset [m] | largest error near each corner [m] |",
        "|---|---|---|---|---|---|---|---|", *law_rows, "",
        "Targets (the tests assert them):", "",
        "| case | figure of merit | target | measured | |", "|---|---|---|---|---|", *target_rows, "",
        "Sweeps: the look-ahead Delta (both laws) and the ILOS gain sigma (the shipped law):", "",
        "![sweeps](pf_sweeps.png)", "",
        "| Delta [m] | law | line: first within 0.2 m | line: for good from | line: overshoot [m] | "
        "circle: offset [m] |", "|---|---|---|---|---|---|",
        *[f"| {d:g} | {'integral LOS + ff' if name == 'line' else 'plain LOS'} | {_s(m['first'])} | "
          f"{_s(m['stays'])} | {m['overshoot']:.2f} | {c:.3f} |" for d, name, m, c in delta_rows], "",
        "| sigma [m/s] | line: for good from | line: overshoot [m] | slope: offset [m] | circle: offset [m] |",
        "|---|---|---|---|---|",
        *[f"| {s:g} | {_s(line['stays'])} | {line['overshoot']:.2f} | {slope['offset']:.3f} | "
          f"{circle['offset']:.3f} |" for s, line, slope, circle in sigma_rows], "",
    ]
    return "\n".join(lines)
