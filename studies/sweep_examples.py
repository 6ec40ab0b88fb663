"""The shipped sweeps (``python -m ssp sweep-example NAME``), each with its plot.

* ``gait-map``: alpha x beta of the open-loop gait (omega = 3 rad/s): mean speed and cost of
  transport as heatmaps;
* ``friction``: the friction ratio c_n / c_t (c_t = 0.1, every link) of the straight gait: mean
  speed and cost of transport against the ratio;
* ``robustness``: the closed loop over the outer-loop gains Kp_v x Kp_xi (paper values in the
  middle): final speed error and heading error as heatmaps, failures marked.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from controller_fmu.snake_controller.controller import ControllerSettings

from .options import positive_int
from .sweep import grid, run_sweep

PAPER = ControllerSettings()

EXAMPLES = {
    "gait-map": ("straight_gait", lambda: grid({"alpha": list(np.linspace(0.2, 1.0, 7)),
                                                 "beta": list(np.linspace(0.3, 1.8, 7))})),
    "friction": ("straight_gait", lambda: [{"plant.c_n": 0.1 * ratio}
                                            for ratio in (1, 2, 5, 10, 20, 50, 100, 200, 500)]),
    "robustness": ("closed_loop", lambda: grid({"Kp_v": list(PAPER.Kp_v * np.array([0.25, 0.5, 1, 2, 4])),
                                                 "Kp_xi": list(PAPER.Kp_xi * np.array([0.25, 0.5, 1, 2, 4]))})),
}


def run_example(name, ssp, out, workers=None, scheduler=None, progress=True):
    """Run the shipped sweep ``name`` into ``out`` and plot it."""
    base, make = EXAMPLES[name]
    rows = run_sweep(ssp, make(), out, base_set=base, workers=workers, scheduler=scheduler,
                     progress=progress)
    return plot_example(name, rows, Path(out))


def _heatmap(ax, rows, xkey, ykey, value, title, fmt="{:.2f}"):
    xs = sorted({r["values"][xkey] for r in rows})
    ys = sorted({r["values"][ykey] for r in rows})
    z = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        if r["status"] == "ok":
            z[ys.index(r["values"][ykey]), xs.index(r["values"][xkey])] = value(r)
    im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{x:.2g}" for x in xs])
    ax.set_yticks(range(len(ys)), [f"{y:.2g}" for y in ys])
    ax.set(xlabel=xkey, ylabel=ykey, title=title)
    for i in range(len(ys)):
        for j in range(len(xs)):
            # dark text on the light end of the colour map, white on the dark end
            light = not np.isnan(z[i, j]) and im.norm(z[i, j]) > 0.6
            ax.text(j, i, "x" if np.isnan(z[i, j]) else fmt.format(z[i, j]), ha="center",
                    va="center", fontsize=7, color="k" if light else "w")
    ax.figure.colorbar(im, ax=ax)


def plot_example(name, rows, out: Path) -> Path:
    """The figure of a shipped sweep."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if name == "gait-map":
        fig, ax = plt.subplots(1, 2, figsize=(12, 5))
        _heatmap(ax[0], rows, "controller.alpha", "controller.beta", lambda r: r["mean_v"],
                 "mean speed [m/s] (last quarter)")
        _heatmap(ax[1], rows, "controller.alpha", "controller.beta", lambda r: r["cot"],
                 "cost of transport (last half)", "{:.3f}")
    elif name == "friction":
        ok = [r for r in rows if r["status"] == "ok"]
        ratio = [r["values"]["plant.c_n[1]"] / 0.1 for r in ok]
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        ax[0].semilogx(ratio, [r["mean_v"] for r in ok], "o-")
        ax[0].set(xlabel="c_n / c_t", ylabel="mean speed [m/s]", title="straight gait, omega = 3 rad/s")
        # at c_n / c_t = 1 the snake hardly moves: the cost of transport (work / distance) runs to
        # 1e17 and would squash the plot; such points (no net motion) are left out, and said so
        moving = [(x, r["cot"]) for x, r in zip(ratio, ok) if np.isfinite(r["cot"]) and r["cot"] < 1e3]
        ax[1].loglog([m[0] for m in moving], [m[1] for m in moving], "o-")
        left_out = len(ok) - len(moving)
        ax[1].set(xlabel="c_n / c_t", ylabel="cost of transport",
                  title=f"{left_out} ratio(s) without net motion left out" if left_out else "")
        for a in ax:
            a.grid(alpha=0.3, which="both")
    else:
        fig, ax = plt.subplots(1, 2, figsize=(12, 5))
        _heatmap(ax[0], rows, "controller.Kp_v", "controller.Kp_xi",
                 lambda r: r["mean_v"] - 1.0, "speed error, mean of last quarter [m/s]")
        _heatmap(ax[1], rows, "controller.Kp_v", "controller.Kp_xi",
                 lambda r: abs(r["final_heading_error"]), "|heading error| at 20 s [rad]")
    fig.suptitle(f"sweep: {name} ({len(rows)} variants; x = failed)")
    fig.tight_layout()
    from cosim.plots import save_figure
    return save_figure(fig, out / f"{name}.png", dpi=100)


def create_command_parser(parser):
    """``sweep-example``: one of the shipped sweeps, with its plot."""
    parser.add_argument("name", choices=list(EXAMPLES), help="which example")
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--out", default=None, help="output folder (default build/sweeps/<name>)")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    ensure_built(args.ssp)
    out = args.out or f"build/sweeps/{args.name}"
    png = run_example(args.name, args.ssp, out, workers=args.workers, scheduler=args.scheduler)
    print(f"wrote {Path(out) / 'summary.csv'} and {png}")
