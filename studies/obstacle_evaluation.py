"""The obstacle study on fields the gait never saw (``make study-obstacles``): tuning fields and
evaluation fields kept apart, distributions over 100 evaluation fields, each rule of the contact
gait switched off alone, and both gaits on the paper's gripping ground.

The fields (every one reproducible from its seed alone):

* tuning fields: seeds TUNING_SEEDS (1 to 20: the report's ten and ten more), radius 0.2 m, at
  least 2 m apart, over x -20..40 m, y -10..10 m, the snake starting along xi* = 0 (the set
  obstacle_aided's field, ``experiments.obstacles.FIELD``), and the report's lattices. Every
  choice about the gait is made on these: its parameters, and which rules it keeps;
* evaluation fields: seeds EVALUATION_SEEDS (1001 to 1100). Each draws, from splitmix64 seeded
  with seed + DRAW_STREAM (a stream apart from the field's own, which uses the seed), three
  uniform numbers u1, u2, u3 in [0, 1): the pegs' radius RADII[0] + (RADII[1] - RADII[0]) u1
  (0.1 to 0.3 m), their least centre distance SPACINGS[0] + (SPACINGS[1] - SPACINGS[0]) u2 (1.6
  to 3 m) and the snake's initial heading -pi + 2 pi u3 (uniform in [-pi, pi)); every link
  starts along that heading, xi* is set to it, and the field's region (the tuning fields' x
  -20..40 m along the heading, y -10..10 m across it) turns with it (``plant.field_angle``).

The gaits (all on isotropic ground, c_t = c_n = 1, unless a row says the paper's ground):
the contact gait (the set obstacle_aided); the same with one rule off: phase following
(``phase_following`` false and omega0 the paper's 3 rad/s), the relief reflex
(``contact_relief`` 0), jam resolution (``jam_speed`` 0: never jammed); the paper's open-loop
gait (obstacle_paper_gait). On the paper's ground (c_t = 0.1, c_n = 10): both gaits among the
evaluation fields, and without pegs.

Metrics of a run: studies.obstacles.locomotion_metrics with the progress along the run's xi*
(from 10 s to 60 s). A rule's benefit is the mean over fields of the paired difference in mean
speed (the whole gait's minus the ablated one's, field by field) with its 95 % bootstrap
interval (scipy.stats.bootstrap, BCa, resampling fields, seeded).

Runs go through the batch runner (cosim.batch.run_batch: the FMUs loaded once per worker,
only the metrics' signals kept) in a process pool, chunks of CHUNK variants; the metrics of
every run are written to ``runs.json`` in the output folder under the hash of their inputs
(the archive's bytes, the study's definition, this module's source), and a rerun with the same
inputs reads them instead of running again.
"""
from __future__ import annotations

import hashlib
import inspect
import json
import math
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from experiments.obstacles import FIELD, OBSTACLE_STOP_TIME
from plant_fmu.snake_plant.field import SplitMix64

from .obstacles import GROUNDS, LATTICES, SINCE, Case, locomotion_metrics, run_lengths

TUNING_SEEDS = tuple(range(1, 21))
EVALUATION_SEEDS = tuple(range(1001, 1101))
RADII = (0.1, 0.3)
SPACINGS = (1.6, 3.0)
DRAW_STREAM = 1 << 32
#: the paper's fixed phase rate [rad/s] (ControllerSettings().omega0): rule 1 off
PAPER_OMEGA = 3.0
#: the contact gait and its ablations: name -> (base set, extra start values)
GAITS = {
    "contact gait": ("obstacle_aided", {}),
    "without phase following": ("obstacle_aided", {"controller.phase_following": 0,
                                                   "controller.omega0": PAPER_OMEGA}),
    "without the relief reflex": ("obstacle_aided", {"controller.contact_relief": 0.0}),
    "without jam resolution": ("obstacle_aided", {"controller.jam_speed": 0.0}),
    "paper gait": ("obstacle_paper_gait", {}),
}
ABLATIONS = ("without phase following", "without the relief reflex", "without jam resolution")
#: the targets of the evaluation (isotropic ground, the 100 fields)
TARGET_SPEED, MEDIAN_SPEED, STRETCH_SPEED = 0.2, 0.4, 0.3
TARGET_JAM, TARGET_FORCE, GRIP_RATIO = 3.0, 300.0, 0.9
CHUNK = 8
SIGNALS_OF_LINK = ("plant.contact_force_t[{i}]", "plant.contact_force_n[{i}]")


@dataclass(frozen=True)
class Field:
    """One peg field: its seed, the pegs' radius, their least centre distance, the snake's
    initial heading (= xi*, the field's angle)."""
    seed: int
    radius: float
    spacing: float
    heading: float

    def values(self, links: int, heading_loop: bool) -> dict:
        """The start values over the sets (x -20..40 m along the heading, y -10..10 m across);
        xi* only where the gait has a heading loop (the paper's open-loop gait has none)."""
        out = {"plant.field_seed": self.seed, "plant.field_r": self.radius, "plant.field_spacing": self.spacing,
               "plant.field_angle": self.heading}
        out.update({f"plant.theta_start[{i}]": self.heading for i in range(1, links + 1)})
        if heading_loop:
            out["controller.xi_ref"] = self.heading
        return out


def evaluation_field(seed: int) -> Field:
    """The evaluation field of ``seed``: radius, spacing and heading drawn from the seed alone
    (module docstring)."""
    rng = SplitMix64(seed + DRAW_STREAM)
    u1, u2, u3 = rng.uniform(), rng.uniform(), rng.uniform()
    return Field(seed, RADII[0] + (RADII[1] - RADII[0]) * u1, SPACINGS[0] + (SPACINGS[1] - SPACINGS[0]) * u2,
                 -math.pi + 2.0 * math.pi * u3)


def tuning_field(seed: int) -> Field:
    """A tuning field: the set obstacle_aided's field with another seed, the snake along xi* = 0."""
    return Field(seed, FIELD["plant.field_r"], FIELD["plant.field_spacing"], 0.0)


@dataclass(frozen=True)
class Run:
    """One run of the study: which fields ("tuning", "evaluation", "open": no pegs), the
    ground, the gait, the field (None: a lattice of ``lattice`` m, or no pegs)."""
    fields: str
    ground: str
    gait: str
    field: Field | None = None
    lattice: float = 0.0

    def start_values(self, links: int) -> dict:
        """This run's start values over its gait's base set."""
        base, extra = GAITS[self.gait]
        values = {**GROUNDS[self.ground], **extra}
        if self.field is not None:
            values.update(self.field.values(links, heading_loop=base == "obstacle_aided"))
        elif self.lattice:
            values.update(Case(self.ground, "lattice", self.lattice).values())
        else:
            values["plant.field_spacing"] = 0.0
        return values

    @property
    def heading(self) -> float:
        """xi*: the field's heading (0 on a lattice or without pegs)."""
        return self.field.heading if self.field is not None else 0.0

    @property
    def key(self) -> str:
        """The run's name in runs.json: fields, ground, gait and where."""
        where = f"seed {self.field.seed}" if self.field else (f"lattice {self.lattice:g}" if self.lattice else "open")
        return f"{self.fields}|{self.ground}|{self.gait}|{where}"


def study_runs(evaluation=EVALUATION_SEEDS, tuning=TUNING_SEEDS, lattices=LATTICES) -> list[Run]:
    """Every run of the study (module docstring)."""
    runs = [Run("tuning", "isotropic", gait, tuning_field(s)) for gait in GAITS for s in tuning]
    runs += [Run("tuning", "isotropic", gait, lattice=d) for gait in GAITS for d in lattices]
    fields = [evaluation_field(s) for s in evaluation]
    runs += [Run("evaluation", "isotropic", gait, f) for gait in GAITS for f in fields]
    runs += [Run("evaluation", "anisotropic", gait, f) for gait in ("contact gait", "paper gait") for f in fields]
    runs += [Run("open", "anisotropic", gait) for gait in ("contact gait", "paper gait")]
    return runs


def _signals(links: int) -> list[str]:
    return ["plant.w_x", "plant.w_y", "plant.power"] + [
        name.format(i=i) for i in range(1, links + 1) for name in SIGNALS_OF_LINK]


def _run_chunk(ssp: str, base_set: str, chunk: list[tuple[str, dict, float]], stop_time: float) -> list:
    """[(key, metrics or {"error": why})] of the chunk's variants (key, values, heading), run in
    this process by the batch runner."""
    from cosim.batch import run_batch
    from cosim.system import as_system
    from snake_system.body import links_in_system, snake_parameters
    system = as_system(ssp)
    mass = float(snake_parameters(system, base_set).m.sum())
    signals = _signals(links_in_system(system))
    runs = run_batch(system, [values for _, values, _ in chunk], base_set, signals, stop_time)
    out = []
    for (key, _, heading), run in zip(chunk, runs):
        if run.status != "ok":
            out.append((key, {"error": run.error}))
        else:
            out.append((key, locomotion_metrics(run.signals, mass, SINCE, heading)))
    return out


def inputs_key(ssp: Path, runs: list[Run], stop_time: float) -> str:
    """The hash of what the runs' metrics depend on: the archive's bytes, the runs (their fields,
    gaits and start values), the horizon and the code that makes a run's metrics."""
    h = hashlib.sha256(Path(ssp).read_bytes())
    h.update(json.dumps([asdict(r) for r in runs], sort_keys=True).encode())
    h.update(json.dumps({name: GAITS[name] for name in GAITS}, sort_keys=True).encode())
    h.update(repr((stop_time, SINCE)).encode())
    for code in (locomotion_metrics, run_lengths, Run.start_values, Field.values, _run_chunk, _signals):
        h.update(inspect.getsource(code).encode())
    return h.hexdigest()


def run_study(ssp, out_dir, runs: list[Run] | None = None, workers: int | None = None, progress: bool = True,
              stop_time: float = OBSTACLE_STOP_TIME) -> dict:
    """{run key: metrics} of every run (``study_runs()`` by default), from ``out_dir``/runs.json
    where it holds them for the same inputs, else run (and written there, atomically)."""
    from cosim.system import as_system
    from fmu_framework.atomic import write_text
    from snake_system.body import links_in_system
    runs = study_runs() if runs is None else runs
    cache = Path(out_dir) / "runs.json"
    key = inputs_key(ssp, runs, stop_time)
    if cache.exists():
        stored = json.loads(cache.read_text())
        if stored.get("key") == key:
            return stored["runs"]
    links = links_in_system(as_system(ssp))
    todo: dict[str, list] = {}
    for run in runs:
        todo.setdefault(GAITS[run.gait][0], []).append((run.key, run.start_values(links), run.heading))
    chunks = [(base, items[k:k + CHUNK]) for base, items in todo.items() for k in range(0, len(items), CHUNK)]
    results: dict = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_run_chunk, str(ssp), base, chunk, stop_time) for base, chunk in chunks]
        bar = _progress(len(runs), progress)
        for future in as_completed(futures):
            for run_key, metrics in future.result():
                results[run_key] = metrics
                bar.update(1)
        bar.close()
    cache.parent.mkdir(parents=True, exist_ok=True)
    write_text(cache, lambda f: json.dump({"key": key, "runs": results}, f, indent=0, allow_nan=True))
    return results


def _progress(total: int, shown: bool):
    from tqdm import tqdm
    return tqdm(total=total, desc="obstacle study", unit="run", disable=not shown)


# ------------------------------------------------------------------ statistics
def speeds_of(results: dict, runs: list[Run], fields: str, ground: str, gait: str) -> np.ndarray:
    """The mean speeds of ``gait`` over the fields of a kind, in seed order (NaN: failed)."""
    return np.array([results[r.key].get("mean_v", np.nan) for r in runs
                     if r.fields == fields and r.ground == ground and r.gait == gait], float)


def distribution(values: np.ndarray) -> dict:
    """Median, 5th and 95th percentiles (linear interpolation), of the finite values; n."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return {"median": math.nan, "p5": math.nan, "p95": math.nan, "n": 0}
    return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
            "n": int(v.size)}


def fraction(values: np.ndarray, test) -> float:
    """The fraction of all values (a failed run, NaN, counts as missing the test) for which
    ``test`` holds."""
    v = np.asarray(values, float)
    return float(np.sum(test(np.nan_to_num(v, nan=np.nan))) / v.size)


def paired_gain(whole: np.ndarray, ablated: np.ndarray, seed: int = 0) -> dict:
    """What a rule adds: the mean of whole - ablated over the fields both finished (paired by
    field), its 95 % bootstrap interval (BCa, 9999 resamples, seeded) and n."""
    from scipy.stats import bootstrap
    d = np.asarray(whole, float) - np.asarray(ablated, float)
    d = d[np.isfinite(d)]
    if np.ptp(d) == 0.0:                                 # every field alike: no spread to resample
        return {"gain": float(d[0]), "low": float(d[0]), "high": float(d[0]), "n": int(d.size)}
    ci = bootstrap((d,), np.mean, confidence_level=0.95, method="BCa", n_resamples=9999,
                   rng=np.random.default_rng(seed)).confidence_interval
    return {"gain": float(np.mean(d)), "low": float(ci.low), "high": float(ci.high), "n": int(d.size)}


def metric_of(results: dict, runs: list[Run], fields: str, ground: str, gait: str, name: str) -> np.ndarray:
    """A metric of ``gait`` over the fields of a kind, in seed order (NaN: failed)."""
    return np.array([results[r.key].get(name, np.nan) for r in runs
                     if r.fields == fields and r.ground == ground and r.gait == gait], float)


def escape_times(results: dict, runs: list[Run], fields: str, ground: str, gait: str) -> np.ndarray:
    """Every jam's length [s] over the fields of a kind: the time from the start of a jam to the
    snake's escape (the last jam of a run may last to its end)."""
    return np.array([j for r in runs if r.fields == fields and r.ground == ground and r.gait == gait
                     for j in results[r.key].get("jams", [])], float)


def summary(results: dict, runs: list[Run] | None = None) -> dict:
    """The study's figures: per gait on the evaluation fields (isotropic), the speed
    distribution, the share of fields at the targets, the longest jam, the peak force, the cost
    of transport and the jams' lengths; each rule's paired benefit on the tuning fields (with
    the lattices) and on the evaluation fields; both gaits on the paper's ground."""
    runs = study_runs() if runs is None else runs
    out: dict = {"gaits": {}, "tuning": {}, "evaluation": {}, "grip": {}}
    for gait in GAITS:
        v = speeds_of(results, runs, "evaluation", "isotropic", gait)
        jam = metric_of(results, runs, "evaluation", "isotropic", gait, "longest_jam")
        force = metric_of(results, runs, "evaluation", "isotropic", gait, "peak_force")
        escapes = escape_times(results, runs, "evaluation", "isotropic", gait)
        out["gaits"][gait] = {
            "speed": distribution(v), "at_target": fraction(v, lambda x: x >= TARGET_SPEED),
            "at_stretch": fraction(v, lambda x: x >= STRETCH_SPEED), "jam": distribution(jam),
            "jam_within": fraction(jam, lambda x: x <= TARGET_JAM), "force": distribution(force),
            "force_within": fraction(force, lambda x: x <= TARGET_FORCE),
            "cot": distribution(metric_of(results, runs, "evaluation", "isotropic", gait, "cot")),
            "escape": distribution(escapes),
            "speeds": v.tolist()}
    for fields in ("tuning", "evaluation"):
        whole = speeds_of(results, runs, fields, "isotropic", "contact gait")
        out[fields]["contact gait"] = {"mean": float(np.nanmean(whole)), "n": int(np.isfinite(whole).sum())}
        for gait in ABLATIONS:
            out[fields][gait] = paired_gain(whole, speeds_of(results, runs, fields, "isotropic", gait))
    for fields in ("evaluation", "open"):
        contact = speeds_of(results, runs, fields, "anisotropic", "contact gait")
        paper = speeds_of(results, runs, fields, "anisotropic", "paper gait")
        out["grip"][fields] = {"contact": float(np.nanmean(contact)), "paper": float(np.nanmean(paper)),
                               "ratio": float(np.nanmean(contact) / np.nanmean(paper))}
    return out


def kept_rules(figures: dict) -> dict:
    """{ablation: whether its rule stays}: a rule whose benefit's 95 % interval on the tuning
    fields lies above 0 stays; one whose interval includes 0 (or lies below) does not help."""
    return {gait: figures["tuning"][gait]["low"] > 0.0 for gait in ABLATIONS}


# ------------------------------------------------------------------ the contact's convergence
#: the contact gait on the first tuning field, 20 s, as the step is refined and the penalty
#: contact stiffened: name -> (contact_k [N/m], max_step [s], rtol); a stiffer contact takes a
#: step shorter by the square root of the stiffness ratio (the RK stability bound, stability.py)
CONVERGENCE = {"k 1e4, step 0.5 ms, rtol 1e-9 (the set)": (1e4, 5e-4, 1e-9),
               "k 1e4, step 0.25 ms, rtol 1e-11": (1e4, 2.5e-4, 1e-11),
               "k 1e4, step 0.125 ms, rtol 1e-12": (1e4, 1.25e-4, 1e-12),
               "k 2e4, step 0.35 ms, rtol 1e-9": (2e4, 3.5e-4, 1e-9),
               "k 4e4, step 0.25 ms, rtol 1e-9": (4e4, 2.5e-4, 1e-9),
               "k 8e4, step 0.125 ms, rtol 1e-9": (8e4, 1.25e-4, 1e-9)}
CONVERGENCE_STOP = 20.0


def contact_convergence(ssp) -> dict:
    """{name: {"first_peak", "late_peak", "first_contact"}}: the peak force on one link within
    1 s of the first contact (before the runs part: a chaotic contact gait's paths diverge
    after), and from 10 s to the end (after they part), for each case of CONVERGENCE."""
    from cosim.master import simulate
    out = {}
    for name, (k, max_step, rtol) in CONVERGENCE.items():
        r = simulate(ssp, "obstacle_aided", start_values={"plant.contact_k": k, "plant.max_step": max_step,
                                                          "plant.rtol": rtol}, stop_time=CONVERGENCE_STOP)
        t = np.asarray(r["time"], float)
        links = sum(1 for n in r.dtype.names if n.startswith("plant.contact_force_t["))
        force = np.max([np.hypot(r[f"plant.contact_force_t[{i}]"], r[f"plant.contact_force_n[{i}]"])
                        for i in range(1, links + 1)], axis=0)
        first = int(np.argmax(force > 1.0))
        out[name] = {"first_contact": float(t[first]),
                     "first_peak": float(force[(t >= t[first]) & (t <= t[first] + 1.0)].max()),
                     "late_peak": float(force[t >= SINCE].max())}
    return out


# ------------------------------------------------------------------ the outputs
def speed_cdf(figures: dict, path: Path) -> Path:
    """The empirical CDF of the mean forward speed over the evaluation fields, per gait."""
    from .plots import pyplot, save_figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for gait, g in figures["gaits"].items():
        v = np.sort(np.asarray(g["speeds"], float))
        ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=gait)
    ax.axvline(TARGET_SPEED, color="k", ls="--", lw=1, label=f"target {TARGET_SPEED:g} m/s")
    ax.set(xlabel="mean forward speed, t = 10 to 60 s [m/s]", ylabel="fraction of the 100 evaluation fields",
           title="isotropic ground, evaluation fields (seeds 1001-1100)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def report_lines(figures: dict) -> list[str]:
    """The study's tables in Markdown (evaluation first; the tuning fields' ablations after)."""
    lines = ["## Evaluation fields (seeds 1001-1100, isotropic ground)", "",
             "| gait | median speed [m/s] | 5th percentile | at >= 0.2 m/s | longest jam, median [s] | "
             "jam <= 3 s | peak force, median [N] | force <= 300 N | CoT, median |",
             "|---|---|---|---|---|---|---|---|---|"]
    for gait, g in figures["gaits"].items():
        lines.append(f"| {gait} | {g['speed']['median']:.3f} | {g['speed']['p5']:.3f} | {g['at_target']:.0%} | "
                     f"{g['jam']['median']:.1f} | {g['jam_within']:.0%} | {g['force']['median']:.0f} | "
                     f"{g['force_within']:.0%} | {g['cot']['median']:.2f} |")
    for fields in ("evaluation", "tuning"):
        lines += ["", f"## What each rule adds, {fields} fields (paired by field, 95 % BCa interval)", "",
                  "| rule switched off | the rule adds [m/s] | 95 % interval |", "|---|---|---|"]
        for gait in ABLATIONS:
            a = figures[fields][gait]
            interval = f"[{a['low']:+.3f}, {a['high']:+.3f}]"
            lines.append(f"| {gait.removeprefix('without ')} | {a['gain']:+.3f} | {interval} |")
    grip = figures["grip"]
    lines += ["", "## The paper's ground (c_t = 0.1, c_n = 10)", "",
              "| pegs | contact gait [m/s] | paper gait [m/s] | ratio |", "|---|---|---|---|",
              *(f"| {label} | {grip[k]['contact']:.3f} | {grip[k]['paper']:.3f} | {grip[k]['ratio']:.2f} |"
                for k, label in (("evaluation", "the evaluation fields"), ("open", "none")))]
    return lines


def write_outputs(figures: dict, out_dir: Path) -> list[Path]:
    """study.md (the tables), speed_cdf.png, figures.json in ``out_dir``."""
    from fmu_framework.atomic import write_text
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [write_text(out_dir / "study.md", lambda f: f.write("\n".join(report_lines(figures)) + "\n")),
            speed_cdf(figures, out_dir / "speed_cdf.png"),
            write_text(out_dir / "figures.json", lambda f: json.dump(figures, f, indent=1, allow_nan=True))]


def create_command_parser(parser):
    """``study-obstacles``: the held-out obstacle study (module docstring)."""
    from ssp.build import add_package_argument

    from .options import positive_int
    add_package_argument(parser, "build/obstacle_aided.ssp")
    parser.add_argument("--out", default="build/obstacle_study",
                        help="output folder: runs.json (the runs' metrics, reused for the same inputs), "
                             "study.md, speed_cdf.png, figures.json (default build/obstacle_study)")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="worker processes (default: the machine's cores)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(execute=_execute)


def _execute(args) -> int:
    from ssp.build import ensure_built
    ssp = ensure_built(args.ssp)
    figures = summary(run_study(ssp, args.out, workers=args.workers, progress=not args.no_progress))
    for path in write_outputs(figures, Path(args.out)):
        print(path)
    return 0
