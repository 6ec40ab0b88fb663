"""``view``: a run's result as one self-contained HTML page (snake_system.viewer): its scene to
scale, played back, linked to time plots; ``--compare`` overlays a second run.

Refused, one line and exit 2, with nothing written: a path that is no readable file, a file that
is no result of a run, a result without the plant's link states (the missing columns named),
two runs of snakes with different link counts, an output path the output rules refuse.
"""
from __future__ import annotations

import json
import sys
import webbrowser
import zipfile
from pathlib import Path

from cosim.outputs import check_output_paths
from cosim.records import check_input_file
from cosim.results import read_result
from snake_system.viewer import write_page

#: the viewer's output format
VIEW_FORMATS = (".html",)


def read_run(path) -> object:
    """The result at ``path`` (CSV or npz, with its .meta.json where there is one); ValueError
    naming the file where it is not a result of a run or its metadata is not JSON."""
    path = check_input_file(path, "result")
    if path.suffix.lower() != ".npz":
        with open(path, "rb") as f:
            first = f.readline(4096).decode("utf-8", "replace").strip().split(",")[0]
        if first != "time":
            raise ValueError(f"result {str(path)!r} is not a result of a run: its first column is "
                             f"{first[:40]!r}, not time (a CSV that run, sweep or simulate() writes)")
    meta = path.with_suffix(".meta.json")
    if meta.exists():
        try:
            json.loads(check_input_file(meta, "metadata").read_text())
        except (ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"metadata {str(meta)!r} is not JSON: {exc}") from None
    try:
        return read_result(path)
    except (ValueError, OSError, KeyError, zipfile.BadZipFile) as exc:
        raise ValueError(f"result {str(path)!r} is not a result of a run: {exc}") from None


def view_path(result_path, out=None) -> Path:
    """Where the page goes: ``out``, else beside the result with the extension .html."""
    return Path(out) if out is not None else Path(result_path).with_suffix(".html")


def write_view(result_path, compare=None, out=None) -> tuple:
    """Write the page of the result at ``result_path`` (and ``compare``); (the path written,
    the page's notes: what it drew without, what differs between the runs)."""
    target = view_path(result_path, out)
    inputs = [result_path] + ([compare] if compare else [])
    check_output_paths({"--out": target}, inputs=inputs, formats={"--out": VIEW_FORMATS})
    runs = [(read_run(result_path), Path(result_path).name)]
    if compare:
        runs.append((read_run(compare), Path(compare).name))
    title = " against ".join(label for _, label in runs)
    return write_page(target, runs, f"snake-cosim view: {title}")


def create_command_parser(parser):
    """``view``: the HTML viewer of a run."""
    parser.add_argument("result", help="a run's result (CSV or npz, with its .meta.json for the scenery)")
    parser.add_argument("--compare", default=None, help="a second run of the same snake, overlaid")
    parser.add_argument("--out", default=None,
                        help="the page to write (.html; default: beside the result, RESULT.html)")
    parser.add_argument("--open", action="store_true", help="open the page in the web browser")
    parser.set_defaults(execute=_execute)


def _execute(args):
    written, notes = write_view(args.result, args.compare, args.out)
    for note in notes:
        print(f"note: {note}")
    print(f"viewer written to {written}")
    if args.open and not webbrowser.open(written.resolve().as_uri()):
        print("warning: no web browser could be started: open the file yourself", file=sys.stderr)
