"""The same system.ssp in every registered runner (cosim.runners.RUNNERS), side by side:
final centre of mass, mean speed over the last 5 s, and the differences to the project master.
"""
from __future__ import annotations

import time

import numpy as np

from cosim import metrics
from cosim.runners import RUNNERS

SETS = ("closed_loop", "straight_gait")


def compare(ssp, parameter_sets=SETS, runners=None) -> list[dict]:
    """Run every runner on every set; one row per (set, runner) with the final CoM, the mean
    speed over the last 5 s and the differences to the first runner (the project master) - or
    the reason a tool could not run."""
    rows = []
    for pset in parameter_sets:
        reference = None
        for runner in (runners or RUNNERS.values()):
            t0 = time.perf_counter()
            try:
                r = runner.run(ssp, pset)
            except Exception as exc:
                rows.append({"set": pset, "tool": runner.label, "error": str(exc)})
                continue
            wall = time.perf_counter() - t0
            pos = np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])
            t = r["time"]
            v = metrics.mean_over(t, r["plant.v"], last=5.0)
            if reference is None:
                reference = (pos, v)
            rows.append({"set": pset, "tool": runner.label, "w_x": pos[0], "w_y": pos[1],
                         "mean_v": v,
                         "d_pos": float(np.linalg.norm(pos - reference[0]) / np.linalg.norm(reference[0])),
                         "d_v": abs(v - reference[1]) / abs(reference[1]), "wall": wall})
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
    parser.add_argument("--set", dest="sets", action="append", default=None,
                        help=f"parameter set, repeatable (default: {', '.join(SETS)})")
    parser.add_argument("--tool", dest="tools", action="append", default=None,
                        choices=sorted(RUNNERS), help="runner, repeatable (default: all)")
    parser.set_defaults(execute=_execute)


def _execute(args):
    runners = [RUNNERS[t] for t in args.tools] if args.tools else None
    rows = compare(args.ssp, tuple(args.sets or SETS), runners)
    print(format_table(rows))
    failed = sum("error" in r for r in rows)
    if failed == len(rows):
        raise ValueError(f"no tool could run {args.ssp!r}: every one of the {len(rows)} runs failed "
                         "(reasons in the table)")
    if failed:
        print(f"{failed} of {len(rows)} runs could not run (reasons in the table)")
