"""The report's section on obstacle-aided locomotion (obstacle_aided.ssp): the paper's open-loop
gait and the contact-aware gait (controller_fmu/snake_controller/contact_gait.py) among pegs,
on isotropic ground (no grip: in open space the centre of mass cannot move) and on the paper's
anisotropic ground, over the ten seeded Poisson-disc fields and four lattices.

Metrics, over t from SINCE = 10 s to the end (60 s; the first 10 s are the start):
* mean forward speed: the centre of mass's progress along xi* = 0 per second;
* jammed: a window of JAM_WINDOW (the paper's gait period, 2 pi / 3 rad/s = 2.09 s) ending at t
  with a progress below JAM_SPEED JAM_WINDOW (0.05 m/s over a gait period); the fraction of
  time jammed, and the longest contiguous jammed interval;
* peak contact force: the largest force of the pegs on one link (|F_i| of contact_force_t, _n);
* cost of transport: positive motor work per weight and distance (cosim.metrics), none for a
  run slower than JAM_SPEED on average (the work moved nothing; its quotient means nothing).
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller_fmu.snake_controller.controller import ControllerSettings
from cosim import metrics
from cosim.results import described, read_result
from cosim.system import as_system
from experiments.obstacles import FIELD, FIELD_SEEDS, ISOTROPIC, LINK_LENGTH
from plant_fmu.snake_plant.field import field_clear_of_body
from plant_fmu.snake_plant.ground import lattice
from snake_system.body import body_meta, snake_parameters
from snake_system.plots import body

from .plots import animation, pyplot, save_figure, viewer_link
from .sweep import run_sweep
from .sweep.outputs import read_runs, variant_meta

_PAPER = ControllerSettings()
SINCE = 10.0
JAM_SPEED = 0.05
JAM_WINDOW = 2.0 * math.pi / _PAPER.omega0
LATTICES = (1.5, 2.0, 2.5, 3.0)
#: the issue's targets on isotropic ground: every field and these lattices at >= TARGET_SPEED,
#: no jam longer than TARGET_JAM, a peak force <= TARGET_FORCE_RATIO x the paper gait's
TARGET_LATTICES = (2.0, 2.5)
TARGET_SPEED, STRETCH_SPEED, TARGET_JAM, TARGET_FORCE_RATIO = 0.2, 0.3, 5.0, 2.0
GROUNDS = {"isotropic": ISOTROPIC, "anisotropic": {"plant.c_t": 0.1, "plant.c_n": 10.0}}
GAITS = {"paper gait": "obstacle_paper_gait", "contact gait": "obstacle_aided"}
#: the contact gait with the paper's heading loop (Kp_xi 0.79, Kd_xi 0.40), for its comparison
PAPER_HEADING = {"controller.Kp_xi": _PAPER.Kp_xi, "controller.Kd_xi": _PAPER.Kd_xi}


@dataclass(frozen=True)
class Case:
    """One ground with one peg arrangement: a seeded field or a lattice of a spacing."""
    ground: str
    kind: str          # "field" or "lattice"
    value: float       # the seed or the spacing

    @property
    def label(self) -> str:
        """``seed 3`` or ``lattice 2.5 m``."""
        return f"seed {int(self.value)}" if self.kind == "field" else f"lattice {self.value:g} m"

    def values(self) -> dict:
        """The start values that make this case from the archive's sets (the field of seed 1)."""
        pegs = ({"plant.field_seed": int(self.value)} if self.kind == "field" else
                {"plant.field_spacing": 0.0, **lattice_values(self.value)})
        return {**GROUNDS[self.ground], **pegs}


def lattice_values(spacing: float) -> dict:
    """A lattice of ``spacing`` over the path: four rows around y = 0 (as the peg_field sweep)."""
    return {"plant.lattice_spacing": spacing, "plant.lattice_x_min": -30.0, "plant.lattice_x_max": 40.0,
            "plant.lattice_y_min": -1.5 * spacing, "plant.lattice_y_max": 1.5 * spacing,
            "plant.lattice_r": FIELD["plant.field_r"]}


def cases(seeds=FIELD_SEEDS, lattices=LATTICES, grounds=tuple(GROUNDS)) -> list[Case]:
    """Every case of the study: the fields, then the lattices, per ground."""
    return [Case(g, "field", s) for g in grounds for s in seeds] + \
        [Case(g, "lattice", s) for g in grounds for s in lattices]


def run_cases(ssp, base_set: str, todo: list[Case], extra: dict | None = None, stop_time: float | None = None,
              workers: int | None = None) -> list:
    """The results of ``base_set`` with each case's values (and ``extra``) over them, run as one
    sweep (npz, in a temporary folder), with the links' half lengths for drawing the body; None
    for a variant that failed."""
    timing = {} if stop_time is None else {"stop_time": stop_time}
    variants = [{**case.values(), **(extra or {}), **timing} for case in todo]
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_sweep(ssp, variants, tmp, base_set=base_set, workers=workers, progress=False,
                         result_format="npz")
        files = [Path(tmp) / "variants" / f"{r['id']}.npz" for r in rows]
        snake = body_meta(as_system(ssp), base_set)     # the variants change no link
        runs = read_runs(Path(tmp))                       # the one sweep of this folder
        key = next(iter(runs), "")
        return [described(read_result(f), snake | variant_meta(runs, key, r["values"]))
                if f.exists() else None for f, r in zip(files, rows)]


def locomotion_metrics(r, mass: float, since: float = SINCE, heading: float = 0.0) -> dict:
    """The section's metrics of one run (see the module docstring), the progress measured along
    ``heading`` (xi*): ``r`` a result or a mapping of its columns (time, the centre of mass,
    power, every link's contact_force_t and _n). ``jams``: the length [s] of every contiguous
    jam, in order (the last one may last to the end of the run)."""
    t = np.asarray(r["time"], float)
    d = np.cos(heading) * np.asarray(r["plant.w_x"], float) + np.sin(heading) * np.asarray(r["plant.w_y"], float)
    sel = t >= since - 1e-9
    mean_v = (d[sel][-1] - d[sel][0]) / (t[sel][-1] - t[sel][0])
    h = t[1] - t[0]
    w = int(round(JAM_WINDOW / h))
    ends = np.arange(w, len(t))
    ends = ends[t[ends] >= since - 1e-9]
    jammed = (d[ends] - d[ends - w]) < JAM_SPEED * JAM_WINDOW
    names = r.dtype.names if hasattr(r, "dtype") else tuple(r)
    n = sum(1 for name in names if name.startswith("plant.contact_force_t["))
    force = np.max([np.hypot(r[f"plant.contact_force_t[{i}]"], r[f"plant.contact_force_n[{i}]"])
                    for i in range(1, n + 1)], axis=0)
    cot = metrics.cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"], mass, t_from=since)[0]
    if not mean_v >= JAM_SPEED:
        cot = float("nan")        # slower than a jam: the work moved nothing, no cost per metre
    jams = [k * h for k in run_lengths(jammed)]
    return {"mean_v": float(mean_v), "jammed": float(jammed.mean()) if len(jammed) else float("nan"),
            "longest_jam": max(jams, default=0.0), "peak_force": float(force[sel].max()), "cot": float(cot),
            "jams": jams}


def run_lengths(flags: np.ndarray) -> list[int]:
    """The lengths of the runs of consecutive true flags, in order."""
    runs, length = [], 0
    for flag in np.asarray(flags, bool).tolist():
        if flag:
            length += 1
        elif length:
            runs.append(length)
            length = 0
    return runs + [length] if length else runs


def field_pegs(ssp, seed: int) -> list:
    """The pegs (x, y, r) the plant puts on the ground for the archive's field of ``seed`` (those
    the straight start body would be inside left out, as the plant does)."""
    system = as_system(ssp)
    value = lambda name: float(system.value_of("obstacle_aided", {}, f"plant.{name}", 0.0))
    params = snake_parameters(system, "obstacle_aided")
    from plant_fmu.snake_plant.model import SnakeModel
    theta = np.zeros(len(params.m))
    x, y = SnakeModel(params).link_positions(theta, (0.0, 0.0))
    return field_clear_of_body(seed, value("field_spacing"), value("field_x_min"), value("field_x_max"),
                               value("field_y_min"), value("field_y_max"), value("field_r"),
                               value("body_radius"), x, y, theta, params.l)


def lattice_pegs(spacing: float) -> list:
    """The pegs (x, y, r) of a lattice case."""
    v = lattice_values(spacing)
    return lattice(spacing, v["plant.lattice_x_min"], v["plant.lattice_x_max"], v["plant.lattice_y_min"],
                   v["plant.lattice_y_max"], v["plant.lattice_r"])


def figure_bodies(runs: dict, pegs: list, out: Path, label: str) -> Path:
    """obstacle_bodies.png: each gait's body every 10 s and its centre's path among the pegs."""
    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(11, 3.6 * len(runs)), layout="constrained", squeeze=False)
    xs = np.concatenate([r["plant.w_x"] for r in runs.values()])
    for ax, (gait, r) in zip(axes[:, 0], runs.items()):
        for x, y, radius in pegs:
            ax.add_patch(plt.Circle((x, y), radius, color="tab:brown", alpha=0.8))
        for k in np.searchsorted(r["time"], np.arange(0.0, r["time"][-1] + 1e-9, 10.0)):
            ex, ey = body(r, min(k, len(r) - 1))
            ax.plot(ex, ey, "-", lw=2.5, label=f"t = {r['time'][min(k, len(r) - 1)]:.0f} s")
        ax.plot(r["plant.w_x"], r["plant.w_y"], "k-", lw=1, label="centre of mass")
        ax.set(title=f"{gait}, {label}", xlabel="x [m]", ylabel="y [m]",
               xlim=(min(xs.min(), 0.0) - 8, xs.max() + 8), ylim=(-8, 8))
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
        ax.grid(alpha=0.3)
    return save_figure(fig, out / "obstacle_bodies.png")


def figure_speeds(table: list[dict], out: Path) -> Path:
    """obstacle_speeds.png: the mean forward speed of each gait in each case, per ground."""
    plt = pyplot()
    grounds = list(dict.fromkeys(row["ground"] for row in table))
    fig, axes = plt.subplots(len(grounds), 1, figsize=(11, 3.4 * len(grounds)), layout="constrained", squeeze=False)
    for ax, ground in zip(axes[:, 0], grounds):
        rows = [row for row in table if row["ground"] == ground]
        labels = list(dict.fromkeys(row["case"] for row in rows))
        at = np.arange(len(labels))
        for j, gait in enumerate(GAITS):
            v = [next(row["mean_v"] for row in rows if row["case"] == c and row["gait"] == gait) for c in labels]
            ax.bar(at + (j - 0.5) * 0.4, v, 0.4, label=gait)
        if ground == "isotropic":
            ax.axhline(TARGET_SPEED, color="k", ls="--", lw=1, label=f"target {TARGET_SPEED:g} m/s")
        ax.set_xticks(at, labels, rotation=30, fontsize=8)
        ax.set(title=f"mean forward speed, t = {SINCE:g} s to the end, {ground} ground", ylabel="m/s")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, out / "obstacle_speeds.png")


def study_table(ssp, todo: list[Case], stop_time=None, workers=None) -> tuple[list[dict], dict]:
    """One row per case and gait (the metrics), and the runs of the first case {gait: result}."""
    mass = float(snake_parameters(as_system(ssp), "obstacle_aided").m.sum())
    table, first = [], {}
    for gait, base_set in GAITS.items():
        for case, r in zip(todo, run_cases(ssp, base_set, todo, stop_time=stop_time, workers=workers)):
            row = {"ground": case.ground, "case": case.label, "kind": case.kind, "value": case.value,
                   "gait": gait}
            row.update(locomotion_metrics(r, mass) if r is not None else dict.fromkeys(
                ("mean_v", "jammed", "longest_jam", "peak_force", "cot"), float("nan")))
            table.append(row)
            if case == todo[0] and r is not None:
                first[gait] = r
    return table, first


def heading_comparison(ssp, todo: list[Case], stop_time=None, workers=None) -> list[dict]:
    """The contact gait on isotropic ground with the paper's heading loop: its metrics per case."""
    mass = float(snake_parameters(as_system(ssp), "obstacle_aided").m.sum())
    iso = [c for c in todo if c.ground == "isotropic"]
    return [{"case": c.label, **(locomotion_metrics(r, mass) if r is not None else {"mean_v": float("nan")})}
            for c, r in zip(iso, run_cases(ssp, "obstacle_aided", iso, PAPER_HEADING, stop_time, workers))]


def targets(table: list[dict]) -> list[str]:
    """The issue's targets on isotropic ground, each a line saying what was reached."""
    iso = [r for r in table if r["ground"] == "isotropic"]
    contact = {r["case"]: r for r in iso if r["gait"] == "contact gait"}
    paper = {r["case"]: r for r in iso if r["gait"] == "paper gait"}
    aimed = [c for c, r in contact.items() if r["kind"] == "field" or r["value"] in TARGET_LATTICES]
    speeds = {c: contact[c]["mean_v"] for c in aimed}
    slow = [c for c, v in speeds.items() if not v >= TARGET_SPEED]
    jams = {c: r["longest_jam"] for c, r in contact.items() if r["kind"] == "field"}
    jammed = [f"{c} ({jams[c]:.1f} s)" for c in jams if not jams[c] <= TARGET_JAM]
    forceful = [f"{c} ({contact[c]['peak_force']:.0f} N against {paper[c]['peak_force']:.0f} N)"
                for c in aimed if not contact[c]["peak_force"] <= TARGET_FORCE_RATIO * paper[c]["peak_force"]]
    stretch = sum(v >= STRETCH_SPEED for v in speeds.values())
    lattices = ", ".join(f"{s:g}" for s in TARGET_LATTICES)
    return [
        f"- speed >= {TARGET_SPEED:g} m/s in every field and on the {lattices} m lattices: {_met(slow)} "
        f"(lowest {min(speeds.values()):.3f} m/s, mean {np.mean(list(speeds.values())):.3f} m/s, best "
        f"{max(speeds.values()):.3f} m/s; {stretch} of {len(speeds)} at the {STRETCH_SPEED:g} m/s stretch)"
        + _where(slow),
        f"- no field jams it longer than {TARGET_JAM:g} s: {_met(jammed)} (longest {max(jams.values()):.1f} s)"
        + _where(jammed),
        f"- peak contact force <= {TARGET_FORCE_RATIO:g} x the paper gait's on the same field or lattice: "
        f"{_met(forceful)} ({len(aimed) - len(forceful)} of {len(aimed)})" + _where(forceful),
    ]


def _met(failed: list) -> str:
    return "met" if not failed else "not met"


def _where(failed: list) -> str:
    return f"; not in {', '.join(failed)}" if failed else ""


COLUMNS = ("ground", "case", "gait", "mean_v", "jammed", "longest_jam", "peak_force", "cot")


def write_study_table(table: list[dict], path: Path) -> Path:
    """The rows as a CSV (atomic), one per case and gait."""
    import csv

    from fmu_framework.atomic import write_text

    def write(f):
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for row in table:
            w.writerow([row[c] if isinstance(row[c], str) else f"{row[c]:.6g}" for c in COLUMNS])
    return write_text(path, write)


def _cell(row: dict) -> str:
    cot = "–" if math.isnan(row["cot"]) else f"{row['cot']:.2f}"
    return (f"{row['mean_v']:+.3f} | {100 * row['jammed']:.0f} % | {row['longest_jam']:.1f} s | "
            f"{row['peak_force']:.0f} N | {cot}")


def markdown_table(table: list[dict]) -> list[str]:
    """The study's table: per ground and case, both gaits' metrics side by side."""
    head = "mean v [m/s] | jammed | longest jam | peak force | CoT"
    lines = [f"| ground | pegs | paper gait: {head} | contact gait: {head} |",
             "|---|---|" + "---|" * 10]
    by = {(r["ground"], r["case"], r["gait"]): r for r in table}
    for ground, case in dict.fromkeys((r["ground"], r["case"]) for r in table):
        lines.append(f"| {ground} | {case} | {_cell(by[ground, case, 'paper gait'])} | "
                     f"{_cell(by[ground, case, 'contact gait'])} |")
    return lines


def obstacle_section(ssp, out, frames: int = 100, seeds=FIELD_SEEDS, lattices=LATTICES,
                     stop_time: float | None = None, workers: int | None = None) -> tuple[list, str]:
    """The section's runs, figures (bodies among the pegs, speeds, the GIF), table and text."""
    out = Path(out)
    todo = cases(seeds, lattices)
    table, first = study_table(ssp, todo, stop_time, workers)
    heading = heading_comparison(ssp, [c for c in todo if c.kind == "field"], stop_time, workers)
    pegs = field_pegs(ssp, int(todo[0].value))
    files = [write_study_table(table, out / "data" / "obstacles.csv"),
             figure_bodies(first, pegs, out, f"isotropic ground, field of {todo[0].label}"),
             figure_speeds(table, out),
             animation(first["contact gait"], out, frames=frames, name="obstacles.gif",
                       label="contact gait", pegs=pegs)]
    page, link = viewer_link([(first[g], g) for g in ("contact gait", "paper gait") if g in first],
                             out / "obstacles.html",
                             f"both gaits in the field of {todo[0].label}")
    return files + [page], _section_text(table, heading) + link


def _mean(rows, gait, ground, key="mean_v") -> float:
    return float(np.mean([r[key] for r in rows if r["gait"] == gait and r["ground"] == ground]))


def _verdict(table: list[dict]) -> str:
    """Whether contact awareness helps or hinders where the ground grips, and why."""
    paper, contact = _mean(table, "paper gait", "anisotropic"), _mean(table, "contact gait", "anisotropic")
    if contact < paper:
        return (f"where the ground grips, contact awareness hinders ({contact / paper:.0%} of the paper "
                "gait's speed): its wave is locked to the body's progress, so it slips little past the "
                f"body, while the paper's wave runs back at {_PAPER.omega0 * LINK_LENGTH / _PAPER.beta:.1f} m/s "
                "and the anisotropic ground turns that slip into thrust.")
    return f"contact awareness helps there too ({contact / paper:.0%} of the paper gait's speed)."


def _section_text(table: list[dict], heading: list[dict]) -> str:
    soft = [r for r in table if r["gait"] == "contact gait" and r["ground"] == "isotropic" and r["kind"] == "field"]
    lines = [
        "", "## Obstacle-aided locomotion: pushing off pegs where the ground gives no grip", "",
        "obstacle_aided.ssp connects the plant's per-link contact forces to the controller, whose "
        "contact-aware gait (`gait_mode = 1`, docs/obstacles.md) locks the serpenoid's phase to the "
        "body's progress (a bend stays where it is on the ground, round the pegs it found), bends a "
        "link away from a peg that pushes it back, and turns aside when jammed. Against the paper's "
        f"open-loop gait, over t = {SINCE:g} s to the end, in the ten seeded Poisson-disc fields and "
        "four lattices, on isotropic ground (c_t = c_n = 1) and on the paper's ground (c_t = 0.1, "
        f"c_n = 10). Jammed: less than {JAM_SPEED:g} m/s over a gait period ({JAM_WINDOW:.2f} s).", "",
        "**These are fields the gait was tuned on** (an appendix to its evaluation): how it does on "
        "100 fields it never saw is the held-out study, `make study-obstacles` "
        "(docs/obstacles.md, \"Results: fields the gait never saw\").", "",
        "![bodies](obstacle_bodies.png)", "", "![speeds](obstacle_speeds.png)", "",
        "![the contact gait among the pegs](obstacles.gif)", "",
        *markdown_table(table), "",
        "Targets (isotropic ground):", "", *targets(table), "",
        f"Mean over the cases: isotropic ground, paper gait {_mean(table, 'paper gait', 'isotropic'):+.3f} m/s, "
        f"contact gait {_mean(table, 'contact gait', 'isotropic'):+.3f} m/s; the paper's anisotropic ground "
        f"among the same pegs, paper gait {_mean(table, 'paper gait', 'anisotropic'):+.3f} m/s, contact gait "
        f"{_mean(table, 'contact gait', 'anisotropic'):+.3f} m/s: {_verdict(table)}", "",
        "The heading loop among pegs: the set softens C_xi to a proportional 0.3. With the paper's "
        f"gains (Kp_xi = {_PAPER.Kp_xi:g}, Kd_xi = {_PAPER.Kd_xi:g}) the contact gait makes "
        f"{np.mean([r['mean_v'] for r in heading]):+.3f} m/s over the fields (lowest "
        f"{min(r['mean_v'] for r in heading):+.3f} m/s, peak force up to "
        f"{max(r.get('peak_force', float('nan')) for r in heading):.0f} N) against "
        f"{np.mean([r['mean_v'] for r in soft]):+.3f} m/s (lowest {min(r['mean_v'] for r in soft):+.3f} m/s): "
        "where pegs deflect the body, a stiff heading loop bends it back into them; softened, it "
        "steers the mean course towards xi* while the pegs decide the way between them.", "",
    ]
    return "\n".join(lines)
