"""``paper``, the main job: build the FMUs and system.ssp, run the paper's closed loop, write
``closed_loop.csv`` and ``closed_loop.png``."""
from __future__ import annotations

from pathlib import Path

from cosim.master import simulate
from experiments.sets import PARAMETER_SETS
from snake_system.plots import plot_closed_loop
from ssp.build import build_all


def run_paper(out_dir="build"):
    """Build what the run needs (the native FMUs for this machine and the two archives; make
    build adds the other platforms, FMI 3.0 and the pythonfmu flavour), run the closed loop,
    write CSV and PNG, print the figures of merit."""
    out = Path(out_dir)
    built = build_all(out, dist=False, cross=False)
    csv = out / "closed_loop.csv"
    result = simulate(built["ssp"], "closed_loop", output=csv)
    values = PARAMETER_SETS["closed_loop"]
    png = plot_closed_loop(result, out / "closed_loop.png", values["v_ref"], values["xi_ref"],
                           "closed loop, v* = 1 m/s, xi* = pi/4 (paper Fig. 12-15)")
    print("built " + ", ".join(str(path) for path in built.values()))
    print(f"wrote {csv} ({len(result)} rows) and {png}")
    print(f"mean v over the last 5 s: {result.mean_of('plant.v', last=5.0):.4f} m/s (v* = 1); "
          f"mean xi: {result.mean_of('plant.xi', last=5.0):.4f} rad (xi* = {values['xi_ref']:.4f})")
    return result


def create_command_parser(parser):
    """``paper``: the main job."""
    parser.add_argument("--out-dir", default="build", help="output folder (default build)")
    parser.set_defaults(execute=lambda args: run_paper(args.out_dir))
