"""The bench rows of obstacle-aided locomotion: the contact-aware loop among pegs
(obstacle_aided.ssp, 60 s), and the paper's closed loop of this build against the build of the
commit before the plant's contact sensing, so that what the sensing costs where there are no
pegs is measured, not assumed: both archives run by this checkout's master, in interleaved
fresh processes (a slow spell of the shared machine hits both alike)."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import in_subprocess, stats
from .routes import c_host_run, master_run, merged

#: the last commit before the plant's contact sensing (cabdc6c added it)
SENSING_BASELINE = "d36354f"
ROOT = Path(__file__).resolve().parents[2]


def contact_loop(obstacle_ssp, rounds=3, repeats=2) -> dict:
    """The obstacle_aided set through the project master: µs a step and its split, real-time
    factor."""
    runs = [in_subprocess(master_run, str(obstacle_ssp), repeats=repeats, parameter_set="obstacle_aided")
            for _ in range(rounds)]
    m = merged(runs)
    return {"per_step_us": m["per_step_us"], "rtf": m["rtf"], "wall_s": m["wall_s"], "steps": m["steps"]}


def contact_search_cost(obstacle_ssp, poses=200, repeats=7, substeps=10) -> dict | None:
    """The compiled plant's RK4 step among the pegs of the obstacle_aided set, from ``poses``
    states of its 60 s run (evenly spaced over it): with the grid search, with a scan of every
    peg (one cell holding them all: the search before the grid), and with no pegs. The
    contact's share of a step (its search and its law) is 1 - (no pegs) / (grid); the search's
    alone, ((search only) - (no pegs)) / (grid), where "search only" is the grid with every
    peg's reach 0 (the same cells, boxes and candidates; no contact). µs per RK4 step, medians
    of interleaved rounds after one of warm-up; None without a C compiler."""
    import numpy as np

    from cosim.master import simulate
    from cosim.system import as_system
    from experiments.obstacles import OBSTACLE_SETS
    from experiments.sets import PEG_MAX_STEP, PEG_V_EPS
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import SnakeModel, kernel, variables
    from plant_fmu.snake_plant.field import field
    from plant_fmu.snake_plant.ground import GroundSettings
    from snake_system.body import snake_parameters

    from .grounds import kernel_library
    lib = kernel_library()
    if lib is None:
        return None
    system = as_system(obstacle_ssp)
    params = snake_parameters(system, "obstacle_aided")
    n = params.n
    f = {k.removeprefix("plant.field_"): v for k, v in OBSTACLE_SETS["obstacle_aided"].items()
         if k.startswith("plant.field_")}
    pegs = field(f["seed"], f["spacing"], f["x_min"], f["x_max"], f["y_min"], f["y_max"], f["r"])
    model = SnakeModel(params, ground=GroundSettings(pegs=tuple(pegs), v_eps=PEG_V_EPS).law_class())
    run = simulate(system, "obstacle_aided")
    rows = np.linspace(0, len(run) - 1, poses).astype(int)
    names = ([f"plant.theta[{i}]" for i in range(1, n + 1)] + [f"plant.theta_dot[{i}]" for i in range(1, n + 1)]
             + ["plant.w_x", "plant.w_y", "plant.w_x_dot", "plant.w_y_dot"])
    states = [np.array([run[name][r] for name in names]) for r in rows]
    u = np.zeros(n - 1)
    plant = kernel.CompiledPlant(lib, model, layout(variables.TABLE, variables.sizes(n), "output"), u)
    packed = kernel.pack(model)
    variants = {"grid": kernel.indexed(lib, packed), "scan": kernel.indexed(lib, packed, cells=1)}
    variants["search only"] = variants["grid"].copy()        # reach 0: found, never touched
    variants["search only"][len(packed) - 3 * len(pegs) + 2:len(packed):3] = 0.0
    variants["no pegs"] = variants["grid"].copy()
    variants["no pegs"][kernel.PACKED_SCALARS.index("P")] = 0
    samples = {name: [] for name in variants}
    for _ in range(repeats + 1):                        # the first round warms up
        for name, values in variants.items():
            plant._params[:] = values                   # in place: the pointer stays
            start = time.perf_counter()
            for q in states:
                plant.step(q, u, PEG_MAX_STEP * substeps, substeps)
            samples[name].append(1e6 * (time.perf_counter() - start) / (poses * substeps))
    us = {name: stats(s[1:]) for name, s in samples.items()}
    return {"pegs": len(pegs), "poses": poses, "rk4_step_us": us,
            "contact_share": 1.0 - us["no pegs"]["median"] / us["grid"]["median"],
            "search_share": (us["search only"]["median"] - us["no pegs"]["median"]) / us["grid"]["median"],
            "scan_contact_share": 1.0 - us["no pegs"]["median"] / us["scan"]["median"],
            "scan_over_grid": us["scan"]["median"] / us["grid"]["median"]}


def baseline_archive(rev: str, folder: Path) -> Path:
    """system.ssp of commit ``rev``, built by that commit's own code (a detached worktree of
    this repository, removed afterwards) into ``folder``."""
    tree = folder / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--force", str(tree), rev],
                   check=True, capture_output=True, text=True)
    try:
        code = ("import sys; from pathlib import Path; from ssp import wiring; from ssp.build import build_archive; "
                "build_archive(Path(sys.argv[1]), wiring.SNAKE_ROBOT)")
        env = {**os.environ, "PYTHONPATH": str(tree)}
        subprocess.run([sys.executable, "-c", code, str(folder / "system.ssp")], cwd=tree, env=env, check=True,
                       capture_output=True, text=True)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
    return folder / "system.ssp"


def sensing_cost(ssp, rev: str = SENSING_BASELINE, rounds=4, repeats=3) -> dict:
    """closed_loop µs a step of ``ssp`` and of ``rev``'s build, medians over interleaved rounds
    (the project master; the C host, which records only the centre of mass, beside it), and
    their ratios; {"error": why} where ``rev``'s build cannot be made (no git, a shallow clone)."""
    with tempfile.TemporaryDirectory(prefix="snake_baseline_") as tmp:
        try:
            old = baseline_archive(rev, Path(tmp))
        except (OSError, subprocess.CalledProcessError) as exc:
            return {"error": f"the build of {rev} could not be made: {getattr(exc, 'stderr', '') or exc}".strip()}
        runs = {"this build": [], rev: []}
        hosts = {"this build": [], rev: []}
        for _ in range(rounds):
            for name, path in (("this build", ssp), (rev, old)):
                runs[name].append(in_subprocess(master_run, str(path), repeats=repeats))
                hosts[name] += c_host_run(path, repeats=repeats)["samples"]
    master = {name: merged(r)["per_step_us"]["total"] for name, r in runs.items()}
    host = {name: stats(samples) for name, samples in hosts.items()}
    return {"baseline": rev, "master_us": master, "c_host_us": host,
            "master_ratio": master["this build"]["median"] / master[rev]["median"],
            "c_host_ratio": host["this build"]["median"] / host[rev]["median"]}


def format_obstacles(r: dict) -> list[str]:
    """The rows: the contact-aware loop, and the sensing's cost against the baseline build."""
    c = r["contact_loop"]
    lines = ["| obstacle-aided locomotion | value | target |", "|---|---|---|",
             f"| contact-aware loop among pegs (obstacle_aided, 60 s): µs a step (master) | "
             f"{c['per_step_us']['total']['median']:.1f} (plant {c['per_step_us']['plant']['median']:.1f}, "
             f"controller {c['per_step_us']['controller']['median']:.1f}) | |",
             f"| … real-time factor | {c['rtf']['median']:.1f} | ≥ 40 |"]
    k = r.get("contact_search")
    if k:
        us = {name: v["median"] for name, v in k["rk4_step_us"].items()}
        lines += [f"| the plant's RK4 step among its {k['pegs']} pegs, µs: grid / scan of every peg / "
                  f"search alone / no pegs | {us['grid']:.2f} / {us['scan']:.2f} / {us['search only']:.2f} / "
                  f"{us['no pegs']:.2f} | |",
                  f"| … the search's share of the grid's step | {100 * k['search_share']:.0f} % | ≤ 25 % |"]
    s = r["sensing_cost"]
    if "error" in s:
        return lines + [f"| closed_loop against the build before the contact sensing | not measured: {s['error']} | |"]
    base = s["baseline"]
    ok = "met" if abs(s["master_ratio"] - 1.0) <= 0.03 else "not met"
    return lines + [
        f"| closed_loop µs a step (master), this build / {base}'s | {s['master_us']['this build']['median']:.2f} / "
        f"{s['master_us'][base]['median']:.2f} = {s['master_ratio']:.3f} | within 3 %: {ok} |",
        f"| closed_loop µs a step (C host), this build / {base}'s | {s['c_host_us']['this build']['median']:.2f} / "
        f"{s['c_host_us'][base]['median']:.2f} = {s['c_host_ratio']:.3f} | |"]
