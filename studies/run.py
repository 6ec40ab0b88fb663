"""``run``: one scenario of an SSP package through the project master, to CSV (and a plot)."""
from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

from cosim.master import SimulationError, simulate
from cosim.outputs import RESULT_FORMATS, check_output_paths, csv_outputs, is_stream, meta_path, plot_formats
from cosim.results import write_csv
from cosim.system import SystemInfo, as_system

from .options import AppendOnce, finite_number, positive_number
from .parameters import check_variant, received_references
from .view import VIEW_FORMATS, view_path, write_view

#: wall seconds after which a run on a terminal shows its progress bar
PROGRESS_DELAY = 2.0


def start_value(text: str):
    """``component.variable=value`` -> (name, value text) for ``-v``."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected component.variable=value")
    return name.strip(), value.strip()


def run_outputs(out=None, plot=None, view=False) -> dict:
    """{what: path} of every file a run may write (a stream --out gets the result only; --view:
    the viewer's page beside --out)."""
    outputs = {f"--out{'' if what == 'output' else ' (' + what + ')'}": path
               for what, path in csv_outputs(out).items()}
    partial = partial_path(out)
    if partial is not None and partial != out:
        outputs["--out (rows kept on failure)"] = partial
    outputs["--plot"] = plot
    if view:
        outputs["--view"] = view_beside(out)
    return outputs


def view_beside(out) -> Path:
    """The viewer's page of ``run --view``: beside the result, RESULT.html; ValueError where
    there is no result file to put it beside."""
    if out is None or is_stream(out):
        raise ValueError("--view writes the viewer beside the result: give --out FILE.csv (a file, not a stream)")
    return view_path(out)


def partial_path(out):
    """Where the rows computed before a failure go: ``<out>.partial.csv``, or the stream
    ``out`` itself (None without --out)."""
    if out is None:
        return None
    return out if is_stream(out) else Path(out).with_suffix(".partial.csv")


def run_formats(plot=None) -> dict:
    """The formats each output option takes, by extension (the plot's asked of matplotlib only
    where there is a plot: loading it costs a run without one a second)."""
    return {"--out": RESULT_FORMATS, "--view": VIEW_FORMATS} | ({"--plot": plot_formats()} if plot else {})


def run_scenario(ssp, parameter_set=None, start_values=None, step=None, start=None, stop=None,
                 out=None, plot=None, view=False):
    """Simulate; on failure keep the rows computed so far in ``<out>.partial.csv``. Start values
    may use bare names and per-link names without index (``v_ref``, ``plant.c_n``), as sweeps
    do; a value the run would not use (``v_ref`` while the guidance gives the set-points) and
    outputs that would overwrite an input or each other are refused before the run. ``view``:
    also write the viewer's page beside ``out`` (RESULT.html)."""
    system = as_system(ssp)
    ssp = system.path
    given = dict(start_values or {})
    start_values = system.resolve(given, unknown="pass")
    parameter_set = parameter_set or system.default_set
    if parameter_set in system.parameter_set_names:
        runs = {"step_size": step, "stop_time": stop}
        check_variant(system, parameter_set, {**start_values, **{k: v for k, v in runs.items() if v is not None}},
                      start=start)
    check_output_paths(run_outputs(out, plot, view), inputs=[ssp], formats=run_formats(plot))
    try:
        with progress_bar(system, start, stop) as progress:
            result = simulate(ssp, parameter_set, start_values, step_size=step, start_time=start,
                              stop_time=stop, output=out, progress=progress)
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
    if view:
        write_view(out)
    return result


def _plot(result, path, system, parameter_set, start_values, given):
    """The four panels, with the set-points the controller received, titled with the set, among
    the run's scene (pegs, patches, the filleted path: as the viewer draws it)."""
    from snake_system.plots import plot_closed_loop
    refs = received_references(result, system, parameter_set, start_values)
    title = f"{parameter_set} ({system.path.name})" + ("" if not given else ", " + ", ".join(
        f"{k}={v}" for k, v in given.items()))
    try:
        plot_closed_loop(result, path, refs["v_ref"], refs["xi_ref"], title)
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
    parser.add_argument("--view", action="store_true",
                        help="also write the viewer's page beside --out (RESULT.html; snake-cosim view)")
    parser.add_argument("--step", type=positive_number, default=None, help="communication step [s]")
    parser.add_argument("--start", type=finite_number, default=None, help="start time [s]")
    parser.add_argument("--stop", type=finite_number, default=None, help="stop time [s]")
    parser.add_argument("--start-value", "-v", type=start_value, action=AppendOnce, default=[],
                        metavar="[COMP.]VAR=VALUE",
                        help="override a parameter, e.g. controller.v_ref=0.5, v_ref=0.5 (one component "
                             "has it) or plant.c_n=5 (every link)")
    parser.set_defaults(execute=_execute)


@contextlib.contextmanager
def progress_bar(system: SystemInfo, start=None, stop=None) -> Iterator:
    """A progress bar of the simulated time on a terminal (stderr), shown once a run has taken
    PROGRESS_DELAY s; yields simulate()'s ``progress`` hook (None where stderr is no terminal)."""
    if not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm
    t0 = system.experiment.start_time if start is None else start
    t1 = system.experiment.stop_time if stop is None else stop
    with tqdm(total=round(t1 - t0, 9), unit="s", delay=PROGRESS_DELAY, file=sys.stderr,
              ncols=min(100, shutil.get_terminal_size((80, 24)).columns),
              bar_format="{l_bar}{bar}| t = {n:.1f} of {total:g} s [{elapsed}<{remaining}]", leave=False) as bar:
        yield lambda t: bar.update(round(t - t0, 9) - bar.n)


def run_summary(result, out=None, plot=None, view=False) -> str:
    """The one line a run ends with: its rows and times, the mean speed and heading over its
    last 5 s, the centre of mass's final position, its warnings' count and every file written."""
    names = set(result.dtype.names)
    said = f"{len(result)} rows, t = {result['time'][0]:g} .. {result['time'][-1]:g} s"
    if {"plant.v", "plant.xi", "plant.w_x", "plant.w_y"} <= names:
        since = max(float(result["time"][0]), float(result["time"][-1]) - 5.0)
        said += (f"; mean v {result.mean_of('plant.v', since=since):.4f} m/s and xi "
                 f"{result.mean_of('plant.xi', since=since):.4f} rad over t >= {since:g} s; final centre of "
                 f"mass ({result.final('plant.w_x'):.3f}, {result.final('plant.w_y'):.3f}) m")
    said += f"; {len((result.meta or {}).get('warnings', []))} warnings"
    written = [] if out is None else [str(path) for path in (out, meta_path(out)) if path is not None]
    written += ([str(plot)] if plot else []) + ([str(view_path(out))] if view else [])
    return said + ("; written: " + ", ".join(written) if written else "; nothing written (give --out FILE.csv)")


def _execute(args):
    result = run_scenario(args.ssp, args.parameter_set, dict(args.start_value), args.step,
                          args.start, args.stop, args.out, args.plot, args.view)
    print(run_summary(result, args.out, args.plot, args.view),
          file=sys.stderr if args.out and is_stream(args.out) else sys.stdout)
