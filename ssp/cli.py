"""Command line: ``python -m ssp {build,run,paper}``; see ``python -m ssp -h``.

Every failure ends with one line ``error: ...`` on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
import zipfile
from pathlib import Path

from . import wiring


def _start_value(text: str):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected component.variable=value")
    return name.strip(), value.strip()


def _one_line(message) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _parser():
    p = argparse.ArgumentParser(prog="python -m ssp", description="Snake robot co-simulation")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build both FMUs and system.ssp")
    b.add_argument("--n-links", type=int, default=6, help="number of links n, 2..64 (default 6)")
    b.add_argument("--out-dir", default="build")
    r = sub.add_parser("run", help="simulate an SSP with the fmpy master, write CSV")
    r.add_argument("ssp", help="path of system.ssp")
    r.add_argument("--set", dest="parameter_set", default=None,
                   help=f"parameter set ({', '.join(wiring.PARAMETER_SETS)}; default: the first)")
    r.add_argument("--out", default=None, help="CSV file (a .meta.json with units goes beside it)")
    r.add_argument("--plot", default=None, help="also write the four-panel PNG here")
    r.add_argument("--step", type=float, default=None, help="communication step [s]")
    r.add_argument("--start", type=float, default=None, help="start time [s]")
    r.add_argument("--stop", type=float, default=None, help="stop time [s]")
    r.add_argument("--start-value", "-v", type=_start_value, action="append", default=[],
                   metavar="COMP.VAR=VALUE", help="override a parameter, e.g. controller.v_ref=0.5")
    pp = sub.add_parser("paper", help="build everything and run the paper's closed loop")
    pp.add_argument("--out-dir", default="build")
    sw = sub.add_parser("sweep", help="run many variants of an SSP (processes or Dask)")
    sw.add_argument("ssp", help="path of system.ssp")
    sw.add_argument("--grid", action="append", default=[], metavar="NAME=START:STOP:NUM",
                    help="a grid axis (or NAME=v1,v2,...); axes combine as a Cartesian product")
    sw.add_argument("--file", default=None, help="variants from a CSV (header = names) or TOML file")
    sw.add_argument("--set", dest="base_set", default="closed_loop", help="base parameter set")
    sw.add_argument("--stop", type=float, default=None, help="stop time of every variant [s]")
    sw.add_argument("--step", type=float, default=None, help="communication step [s]")
    sw.add_argument("--out", default="build/sweep", help="output folder (resumes if it exists)")
    sw.add_argument("--workers", type=int, default=None, help="worker processes (default: cores)")
    sw.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    sw.add_argument("--no-progress", action="store_true")
    ex = sub.add_parser("sweep-example", help="the shipped sweeps, with their plots")
    ex.add_argument("name", choices=["gait-map", "friction", "robustness"])
    ex.add_argument("--ssp", default="build/system.ssp")
    ex.add_argument("--out", default=None, help="default: build/sweeps/<name>")
    ex.add_argument("--workers", type=int, default=None)
    ex.add_argument("--scheduler", default=None)
    dp = sub.add_parser("design", help="controller analysis and design report (build/design/)")
    dp.add_argument("--ssp", default="build/system.ssp", help="built if missing")
    dp.add_argument("--out", default="build/design")
    dp.add_argument("--write-gains", action="store_true",
                    help="store the tuned gains in ssp/tuned_gains.json (the 'tuned' parameter set)")
    rp = sub.add_parser("report", help="reproduce the paper's figures and metrics (build/report/)")
    rp.add_argument("--ssp", default="build/system.ssp", help="built if missing")
    rp.add_argument("--out", default="build/report")
    rp.add_argument("--frames", type=int, default=100, help="frames of snake.gif")
    return p


def run_paper(out_dir="build"):
    """The main job: build FMUs and SSP, run the closed loop, write CSV and PNG."""
    from .master import simulate
    from .package import build_all
    from .plots import plot_closed_loop
    out = Path(out_dir)
    built = build_all(out)
    csv = out / "closed_loop.csv"
    result = simulate(built["ssp"], "closed_loop", output=csv)
    values = wiring.PARAMETER_SETS["closed_loop"]
    png = plot_closed_loop(result, out / "closed_loop.png", values["v_ref"], values["xi_ref"],
                           "closed loop, v* = 1 m/s, xi* = pi/4 (paper Fig. 12-15)")
    sel = result["time"] >= result["time"][-1] - 5.0
    print(f"built {built['plant']}, {built['controller']}, {built['ssp']}")
    print(f"wrote {csv} ({len(result)} rows) and {png}")
    print(f"mean v over the last 5 s: {result['plant.v'][sel].mean():.4f} m/s (v* = 1); "
          f"mean xi: {result['plant.xi'][sel].mean():.4f} rad (xi* = {values['xi_ref']:.4f})")
    return result


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from .master import SimulationError
    try:
        if args.command == "build":
            from .package import build_all
            for path in build_all(args.out_dir, args.n_links).values():
                print(path)
        elif args.command == "paper":
            run_paper(args.out_dir)
        elif args.command == "sweep":
            from .sweep import grid, parse_grid, read_variants_file, run_sweep
            variants = grid([parse_grid(g) for g in args.grid]) if args.grid else []
            if args.file:
                variants += read_variants_file(args.file)
            if not variants:
                raise ValueError("no variants: give --grid NAME=START:STOP:NUM and/or --file")
            for v in variants:
                if args.stop is not None:
                    v.setdefault("stop_time", args.stop)
                if args.step is not None:
                    v.setdefault("step_size", args.step)
            rows = run_sweep(args.ssp, variants, args.out, base_set=args.base_set,
                             workers=args.workers, scheduler=args.scheduler,
                             progress=not args.no_progress)
            bad = sum(r["status"] != "ok" for r in rows)
            print(f"{len(rows)} variants, {bad} failed; summary: {Path(args.out) / 'summary.csv'}")
        elif args.command == "sweep-example":
            from .sweep_examples import run_example
            out = args.out or f"build/sweeps/{args.name}"
            png = run_example(args.name, args.ssp, out, workers=args.workers, scheduler=args.scheduler)
            print(f"wrote {Path(out) / 'summary.csv'} and {png}")
        elif args.command == "design":
            from .design_report import run_design
            if not Path(args.ssp).exists():
                from .package import build_all
                build_all(Path(args.ssp).parent)
            index, gains = run_design(args.ssp, args.out, write_gains=args.write_gains)
            print(f"wrote {index}; tuned gains: " + ", ".join(f"{k}={v:.4g}" for k, v in gains.items()))
        elif args.command == "report":
            from .report import build_report
            if not Path(args.ssp).exists():
                from .package import build_all
                build_all(Path(args.ssp).parent)
            files = build_report(args.ssp, args.out, frames=args.frames)
            print(f"wrote {len(files)} files; open {files[0]}")
        else:
            from .master import simulate
            result = simulate(args.ssp, args.parameter_set, dict(args.start_value),
                              step_size=args.step, start_time=args.start, stop_time=args.stop,
                              output=args.out)
            if args.plot:
                from .plots import plot_closed_loop
                plot_closed_loop(result, args.plot)
            print(f"{len(result)} rows, t = {result['time'][0]:g} .. {result['time'][-1]:g} s"
                  + (f", written to {args.out}" if args.out else ""))
    except SimulationError as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        if args.command == "run" and args.out and exc.partial is not None and len(exc.partial):
            from .master import write_csv
            partial = Path(args.out).with_suffix(".partial.csv")
            write_csv(exc.partial, partial)
            print(f"error: rows up to the failure kept in {partial}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, FileNotFoundError, zipfile.BadZipFile, OSError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"error: {_one_line(message)}", file=sys.stderr)
        return 2
    return 0
