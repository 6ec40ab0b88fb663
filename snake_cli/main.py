"""The command line, ``snake-cosim COMMAND ...`` (also ``python -m ssp COMMAND ...``).

Each command's parser sits next to the code it drives, as ``create_command_parser(parser)`` in
that module (which sets ``execute``); this module only puts them together and turns every
failure into one line ``error: ...`` on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
import warnings
import zipfile

from fmu_framework.numbers import NEGATIVE

#: command -> (module with create_command_parser, help)
COMMANDS = {
    "build": ("ssp.build", "build the plant, controller and guidance FMUs, the container FMUs, "
                          "system.ssp and path_following.ssp"),
    "run": ("studies.run", "simulate an SSP with the project master, write CSV"),
    "view": ("studies.view", "a run's result as an HTML page: its scene played back, linked to "
                             "time plots (or a sweep's folder: its summary and variants)"),
    "info": ("studies.info", "an archive's parameter sets, components and variables, or an FMU's"),
    "paper": ("studies.paper", "build everything and run the paper's closed loop (main job)"),
    "sweep": ("studies.sweep", "run many variants of an SSP (processes or Dask)"),
    "fit": ("studies.fit", "estimate parameters from a recorded run (least squares)"),
    "sweep-example": ("studies.sweep_examples", "the shipped sweeps, with their plots"),
    "report": ("studies.report", "reproduce the paper's figures and metrics (build/report/)"),
    "design": ("studies.design_report", "controller analysis and design report (build/design/)"),
    "bench": ("studies.bench", "benchmark: table on stdout, JSON in build/bench.json"),
    "cross-tool": ("studies.cross_tool", "the same SSP in every registered runner, side by side"),
    "study-obstacles": ("studies.obstacle_evaluation", "the obstacle study on held-out fields "
                                                       "(build/obstacle_study/)"),
    "evidence": ("studies.evidence.run", "measure every figure the docs state (docs/evidence.json)"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser, a usage error as one line ``error: ...`` (exit code 2); ``--help``
    shows the usage. A negative number by the numbers' grammar is a value (argparse's own
    rule reads ``-1e-3`` as an option)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE       # the numbers' grammar (fmu_framework.numbers)

    def error(self, message):
        """Exit 2 with ``message`` as one line."""
        self.exit(2, f"error: {self.prog}: {_one_line(message)} (see {self.prog} --help)\n")


def build_parser(commands=()) -> argparse.ArgumentParser:
    """The parser; the sub-parsers of ``commands`` are complete (their modules imported), the
    others only named, so that ``--help`` and a command start without importing what the other
    commands need (python-control, scipy, matplotlib)."""
    parser = OneLineParser(prog="snake-cosim",
                                     description="Snake robot co-simulation (FMI 2.0 / SSP 1.0)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, text) in COMMANDS.items():
        command = sub.add_parser(name, help=text, description=text)
        if name in commands:
            importlib.import_module(module).create_command_parser(command)
    return parser


def command_named(argv) -> str | None:
    """The command ``argv`` asks for: its first word that is one."""
    return next((word for word in argv if word in COMMANDS), None)


def _one_line(message) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


class Terminated(BaseException):
    """SIGTERM arrived outside a run's stepping (which stops on it by itself)."""


def _terminate(_signum, _frame):
    raise Terminated


def main(argv=None) -> int:
    """Run the command ``argv`` asks for: 0, or 2 (130/143 for a signal) with one line 'error:
    ...' on stderr; each warning of a run (an FMU's, a bound's) once as 'warning: ...'. A
    signal at any moment ends the command so: within a run's stepping the
    master stops between steps and keeps the rows; elsewhere (e.g. writing a CSV) SIGINT and
    SIGTERM end it at once, the atomic writes leaving no half-written file."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser([command_named(argv)]).parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        return _run(args)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _show_warning(message, category, _filename, _lineno, _file=None, _line=None):
    """A run's warning (cosim.notices) as one line ``warning: ...`` on stderr; others as Python
    shows them."""
    from cosim.notices import SimulationWarning
    if issubclass(category, SimulationWarning):
        print(f"warning: {_one_line(message)}", file=sys.stderr)
    else:
        print(warnings.formatwarning(message, category, _filename, _lineno, _line), end="",
              file=sys.stderr)


def _run(args) -> int:
    from cosim.notices import SimulationWarning
    with warnings.catch_warnings():
        warnings.simplefilter("once", SimulationWarning)     # each text once, whatever the run
        warnings.showwarning = _show_warning
        return _execute(args)


def _execute(args) -> int:
    """The command; the master's errors (cosim's SimulationError, imported only once something
    failed: a command may start work before it imports the project, as ``sweep`` starts its
    workers) and bad input as one line."""
    try:
        args.execute(args)
    except KeyboardInterrupt:
        print("error: interrupted (SIGINT)", file=sys.stderr)
        return 130
    except Terminated:
        print("error: interrupted (SIGTERM)", file=sys.stderr)
        return 143
    except Exception as exc:
        from cosim.instance import SimulationError
        if isinstance(exc, SimulationError):
            print(f"error: {_one_line(exc)}", file=sys.stderr)
            return {"SIGINT": 130, "SIGTERM": 143}.get(exc.interrupted, 2)
        if not isinstance(exc, (ValueError, KeyError, FileNotFoundError, zipfile.BadZipFile, OSError)):
            raise
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"error: {_one_line(message)}", file=sys.stderr)
        return 2
    return 0
