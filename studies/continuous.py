"""The report's "Continuous loop against the sampled loop" section: the paper's Simulink model
is continuous in time; the project's archive samples it at h. The continuous loop here is every
FMU through Model Exchange as one ODE (cosim.continuous.continuous_run); the sampled loops are
the co-simulation at h = 10, 5, 1 ms (and 0.1 ms), all through the same C model code.

Data: ``data/continuous_closed_loop.csv`` (the continuous run), ``data/sampled_vs_continuous.csv``
(the table's rows).
"""
from __future__ import annotations

import numpy as np

from cosim.continuous import continuous_run
from cosim.master import simulate
from fmu_framework.atomic import write_text

from .plots import pyplot, save_figure, write_table

STEPS = (0.01, 0.005, 0.001)                    # s, the sampled loops of the figure
SETS = ("closed_loop", "coulomb_gait", "stick_slip_gait", "peg_field")


def path_length(r) -> float:
    """The path length of the centre of mass."""
    return float(np.sum(np.hypot(np.diff(r["plant.w_x"]), np.diff(r["plant.w_y"]))))


def deviation(sampled, continuous, h) -> np.ndarray:
    """The distance between the two centres of mass at the continuous run's output points."""
    at = [int(round(t / h)) for t in continuous["time"]]
    return np.hypot(sampled["plant.w_x"][at] - continuous["plant.w_x"],
                    sampled["plant.w_y"][at] - continuous["plant.w_y"])


def figure_sampled(continuous, sampled: dict, out):
    """The centre of mass of the continuous loop and of the sampled ones, and their distance
    to it over time (log scale)."""
    plt = pyplot()
    fig, (path, gap) = plt.subplots(1, 2, figsize=(12, 4.2), layout="constrained")
    path.plot(continuous["plant.w_x"], continuous["plant.w_y"], lw=2.0, color="k", label="continuous (ME)")
    for h, r in sampled.items():
        path.plot(r["plant.w_x"], r["plant.w_y"], lw=0.9, ls="--", label=f"sampled, h = {h * 1e3:g} ms")
        gap.semilogy(continuous["time"][1:], deviation(r, continuous, h)[1:], lw=1.0, label=f"h = {h * 1e3:g} ms")
    path.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title="closed loop: centre of mass")
    gap.set(xlabel="t [s]", ylabel="|w_sampled - w_continuous| [m]", title="distance to the continuous loop")
    for ax in (path, gap):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, out / "continuous_vs_sampled.png")


def continuous_section(ssp, out) -> tuple[list, str]:
    """Runs, figure, data and the section's Markdown."""
    continuous = continuous_run(ssp, "closed_loop")
    write_table(out / "data" / "continuous_closed_loop.csv",
                {"time": continuous["time"], "w_x": continuous["plant.w_x"], "w_y": continuous["plant.w_y"]})
    sampled = {h: simulate(ssp, "closed_loop", step_size=h) for h in STEPS}
    files = [figure_sampled(continuous, sampled, out)]
    distance = path_length(continuous)
    rows = [("closed_loop", h, float(deviation(r, continuous, h).max()), distance) for h, r in sampled.items()]
    for name in SETS:
        reference = continuous if name == "closed_loop" else continuous_run(ssp, name)
        r = simulate(ssp, name, step_size=1e-4)
        rows.append((name, 1e-4, float(deviation(r, reference, 1e-4).max()), path_length(reference)))
    table = "set,h,max_deviation,distance\n" + "".join(f"{n},{h!r},{d!r},{L!r}\n" for n, h, d, L in rows)
    write_text(out / "data" / "sampled_vs_continuous.csv", lambda f: f.write(table))
    return files, render(rows)


def render(rows) -> str:
    """The section: the figure and the table (h, the largest distance to the continuous loop,
    that over the distance travelled)."""
    lines = ["", "## The continuous loop against the sampled loop", "",
             "The paper's controller and plant are continuous in time (its Simulink model); the "
             "archive runs them sampled, every signal held over h. Here the continuous loop is the "
             "FMUs' Model Exchange interface integrated as one ODE with event location "
             "(`cosim.continuous.continuous_run`, DOP853, rtol 1e-9); the sampled loops are the "
             "co-simulation of the same C model at h. The sampled loop converges to the continuous "
             "one at first order in h.", "",
             "![continuous against sampled](continuous_vs_sampled.png)", "",
             "| set | h [ms] | largest distance to the continuous loop [m] | / distance travelled |",
             "|---|---|---|---|"]
    for name, h, worst, distance in rows:
        lines.append(f"| {name} | {h * 1e3:g} | {worst:.3g} | {worst / distance:.2e} |")
    lines += ["", "The peg field's contacts amplify a sampling error along the contact sequence: "
              "its sampled run follows the continuous one closely for the first seconds and departs "
              "later (docs/limits.md).", ""]
    return "\n".join(lines)
