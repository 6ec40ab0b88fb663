"""``run``: one scenario of an SSP package through the project master, to CSV (and a plot)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cosim.master import SimulationError, simulate
from cosim.outputs import RESULT_FORMATS, check_output_paths, csv_outputs, is_stream, plot_formats
from cosim.results import write_csv
from cosim.system import SystemInfo, as_system

from .options import AppendOnce, finite_number, positive_number
from .parameters import check_variant, effective, received_references


def start_value(text: str):
    """``component.variable=value`` -> (name, value text) for ``-v``."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected component.variable=value")
    return name.strip(), value.strip()


def run_outputs(out=None, plot=None) -> dict:
    """{what: path} of every file a run may write (a stream --out gets the result only)."""
    outputs = {f"--out{'' if what == 'output' else ' (' + what + ')'}": path
               for what, path in csv_outputs(out).items()}
    partial = partial_path(out)
    if partial is not None and partial != out:
        outputs["--out (rows kept on failure)"] = partial
    outputs["--plot"] = plot
    return outputs


def partial_path(out):
    """Where the rows computed before a failure go: ``<out>.partial.csv``, or the stream
    ``out`` itself (None without --out)."""
    if out is None:
        return None
    return out if is_stream(out) else Path(out).with_suffix(".partial.csv")


def run_formats() -> dict:
    """The formats each output option takes, by extension."""
    return {"--out": RESULT_FORMATS, "--plot": plot_formats()}


def run_scenario(ssp, parameter_set=None, start_values=None, step=None, start=None, stop=None,
                 out=None, plot=None):
    """Simulate; on failure keep the rows computed so far in ``<out>.partial.csv``. Start values
    may use bare names and per-link names without index (``v_ref``, ``plant.c_n``), as sweeps
    do; a value the run would not use (``v_ref`` while the guidance gives the set-points) and
    outputs that would overwrite an input or each other are refused before the run."""
    system = as_system(ssp)
    ssp = system.path
    given = dict(start_values or {})
    start_values = system.resolve(given, unknown="pass")
    parameter_set = parameter_set or system.default_set
    if parameter_set in system.parameter_set_names:
        runs = {"step_size": step, "stop_time": stop}
        check_variant(system, parameter_set, {**start_values, **{k: v for k, v in runs.items() if v is not None}},
                      start=start)
    check_output_paths(run_outputs(out, plot), inputs=[ssp],
                       formats=run_formats() if plot else {"--out": RESULT_FORMATS})
    try:
        result = simulate(ssp, parameter_set, start_values, step_size=step, start_time=start,
                          stop_time=stop, output=out)
    except SimulationError as exc:
        if out and exc.partial is not None and len(exc.partial):
            partial = partial_path(out)
            write_csv(exc.partial, partial)
            print(f"error: rows up to the failure kept in {partial}", file=sys.stderr)
        if given and exc.args:          # the values the user gave, beside what went wrong
            exc.args = (f"{exc.args[0]} (run with " + ", ".join(f"{k}={v}" for k, v in
                                                                 given.items()) + ")", *exc.args[1:])
        raise
    if plot:
        _plot(result, plot, system, parameter_set, start_values, given)
    return result


def guidance_path(system: SystemInfo, parameter_set, values, points=200):
    """(x, y) of the guidance's path (polyline or circle) where the system has a guidance."""
    if "guidance" not in system.components:
        return None
    value = effective(system, parameter_set, values)
    g = lambda name, default: value(f"guidance.{name}", default)
    if g("path_type", 0) == 1:
        s = np.linspace(0.0, 2.0 * np.pi, points)
        r = g("circle_radius", 10.0)
        return g("circle_x", 0.0) + r * np.cos(s), g("circle_y", 10.0) + r * np.sin(s)
    k = range(1, int(g("wp_count", 2)) + 1)
    x, y = [g(f"wp_x[{i}]", 0.0) for i in k], [g(f"wp_y[{i}]", 0.0) for i in k]
    if g("closed", 0) == 1:
        x, y = x + x[:1], y + y[:1]
    return np.array(x), np.array(y)


def _plot(result, path, system, parameter_set, start_values, given):
    """The four panels, with the set-points the controller received, titled with the set."""
    from snake_system.plots import plot_closed_loop
    refs = received_references(result, system, parameter_set, start_values)
    title = f"{parameter_set} ({system.path.name})" + ("" if not given else ", " + ", ".join(
        f"{k}={v}" for k, v in given.items()))
    try:
        plot_closed_loop(result, path, refs["v_ref"], refs["xi_ref"], title,
                         guidance_path(system, parameter_set, start_values))
    except OSError as exc:
        raise ValueError(f"--plot {str(path)!r} cannot be written: {exc.strerror or exc}") from None


def create_command_parser(parser):
    """``run``: simulate an SSP with the project master, write CSV."""
    parser.add_argument("ssp", help="SSP archive to run (build/system.ssp, build/path_following.ssp)")
    parser.add_argument("--set", dest="parameter_set", default=None,
                        help="parameter set of the archive (default: its default set, the one "
                             "SystemStructure.ssd binds; `snake-cosim cross-tool ARCHIVE "
                             "--list-sets` lists them, and an unknown name is refused with the list)")
    parser.add_argument("--out", default=None,
                        help="result file, CSV (.csv) or npz (.npz) by its extension (a .meta.json "
                             "with units goes beside it); '-', a device or a FIFO gets the CSV "
                             "as a stream and no side file; without it, nothing is written")
    parser.add_argument("--plot", default=None,
                        help="also write the four-panel figure here, in the format its extension "
                             "names (.png, .svg, .pdf, ...)")
    parser.add_argument("--step", type=positive_number, default=None, help="communication step [s]")
    parser.add_argument("--start", type=finite_number, default=None, help="start time [s]")
    parser.add_argument("--stop", type=finite_number, default=None, help="stop time [s]")
    parser.add_argument("--start-value", "-v", type=start_value, action=AppendOnce, default=[],
                        metavar="[COMP.]VAR=VALUE",
                        help="override a parameter, e.g. controller.v_ref=0.5, v_ref=0.5 (one component "
                             "has it) or plant.c_n=5 (every link)")
    parser.set_defaults(execute=_execute)


def _execute(args):
    result = run_scenario(args.ssp, args.parameter_set, dict(args.start_value), args.step,
                          args.start, args.stop, args.out, args.plot)
    print(f"{len(result)} rows, t = {result['time'][0]:g} .. {result['time'][-1]:g} s"
          + (f", written to {args.out}" if args.out else "; nothing written (give --out FILE.csv)"),
          file=sys.stderr if args.out and is_stream(args.out) else sys.stdout)
