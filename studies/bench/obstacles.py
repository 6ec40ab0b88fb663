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
             f"| … real-time factor | {c['rtf']['median']:.1f} | |"]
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
