"""The same system.ssp in every registered runner (snake_system.runners.RUNNERS), side by side:
final centre of mass, mean speed over the last 5 s, and the differences to the project master
(relative to the master's value, or to the snake's motion where that value is near zero).
"""
from __future__ import annotations

import time

import numpy as np

from cosim import metrics
from cosim.system import as_system
from snake_system.body import snake_parameters
from snake_system.runners import RUNNERS

from .options import AppendOnce

SETS = ("closed_loop", "straight_gait")
#: the runner every difference is measured against
REFERENCE = "master"


def default_sets(system) -> tuple[str, ...]:
    """The sets compared without --set: those of SETS the archive has, else its default set."""
    return tuple(s for s in SETS if s in system.parameter_set_names) or (system.default_set,)


def scales(system, parameter_set, t) -> tuple[float, float]:
    """(position scale [m], speed scale [m/s]) of the relative differences: the reference's
    value, but never below the snake's body length L (position) or L per run time (speed), so
    that a difference to a value near zero is measured against the motion, not against 0."""
    params = snake_parameters(system, parameter_set)
    length = float(2.0 * params.l.sum())
    return length, length / max(float(t[-1] - t[0]), 1e-300)


def compare(ssp, parameter_sets=None, runners=None) -> list[dict]:
    """Run every runner on every set (default: :func:`default_sets`; one not in the archive is
    refused, naming the archive's); one row per (set, runner) with the final CoM, the mean
    speed over the last 5 s and the differences to the project master (run first, as the
    reference, whether or not ``runners`` include it): |difference| / max(|master's value|,
    :func:`scales`) - or the reason a tool could not run."""
    system = as_system(ssp)
    sets = tuple(parameter_sets or default_sets(system))
    unknown = [s for s in sets if s not in system.parameter_set_names]
    if unknown:
        raise ValueError(f"parameter set {unknown[0]!r} is not in {str(system.path)!r}; known: "
                         f"{', '.join(system.parameter_set_names)}")
    runners = list(runners or RUNNERS.values())
    rows = []
    for pset in sets:
        master = RUNNERS[REFERENCE].run(system.path, pset)
        ref_pos = np.array([master["plant.w_x"][-1], master["plant.w_y"][-1]])
        ref_v = metrics.mean_over(master["time"], master["plant.v"], last=5.0)
        pos_scale, v_scale = scales(system, pset, master["time"])
        for runner in runners:
            t0 = time.perf_counter()
            try:
                r = runner.run(system.path, pset)
            except Exception as exc:
                rows.append({"set": pset, "tool": runner.label, "error": str(exc)})
                continue
            wall = time.perf_counter() - t0
            pos = np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])
            v = metrics.mean_over(r["time"], r["plant.v"], last=5.0)
            rows.append({"set": pset, "tool": runner.label, "w_x": pos[0], "w_y": pos[1],
                         "mean_v": v,
                         "d_pos": float(np.linalg.norm(pos - ref_pos) / max(np.linalg.norm(ref_pos), pos_scale)),
                         "d_v": abs(v - ref_v) / max(abs(ref_v), v_scale), "wall": wall})
    return rows


def format_table(rows) -> str:
    """The comparison as a fixed-width table, a line per (set, tool)."""
    lines = [f"{'set':14} {'tool':32} {'w_x [m]':>10} {'w_y [m]':>10} {'mean v':>8} "
             f"{'d pos':>8} {'d v':>8} {'wall s':>7}"]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['set']:14} {r['tool']:32} could not run: {r['error']}")
        else:
            lines.append(f"{r['set']:14} {r['tool']:32} {r['w_x']:10.4f} {r['w_y']:10.4f} "
                         f"{r['mean_v']:8.4f} {100 * r['d_pos']:7.3f}% {100 * r['d_v']:7.3f}% "
                         f"{r['wall']:7.2f}")
    return "\n".join(lines)


def create_command_parser(parser):
    """``cross-tool``: run the package in every registered runner and print the table."""
    parser.add_argument("ssp", nargs="?", default="build/system.ssp",
                        help="SSP archive (default build/system.ssp; also build/path_following.ssp "
                             "with --set line, zigzag or circle)")
    parser.add_argument("--set", dest="sets", action=AppendOnce, default=None,
                        help=f"parameter set of the archive, repeatable (default: those of "
                             f"{', '.join(SETS)} it has, else its default set)")
    parser.add_argument("--list-sets", action="store_true",
                        help="list the archive's parameter sets and exit")
    parser.add_argument("--tool", dest="tools", action=AppendOnce, default=None,
                        choices=sorted(RUNNERS), help="runner, repeatable (default: all)")
    parser.set_defaults(execute=_execute)


def _execute(args):
    if args.list_sets:
        system = as_system(args.ssp)
        print("\n".join(system.parameter_set_names))
        return
    runners = [RUNNERS[t] for t in args.tools] if args.tools else None
    rows = compare(args.ssp, tuple(args.sets or ()), runners)
    print(format_table(rows))
    failed = sum("error" in r for r in rows)
    if failed == len(rows):
        raise ValueError(f"no tool could run {args.ssp!r}: every one of the {len(rows)} runs failed "
                         "(reasons in the table)")
    if failed:
        print(f"{failed} of {len(rows)} runs could not run (reasons in the table)")
