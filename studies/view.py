"""``view``: a run's result as one self-contained HTML page (snake_system.viewer): its scene to
scale, played back, linked to time plots; ``--compare`` overlays a second run. A sweep's folder
as a page of its summary (a sortable table, a scatter of two metrics) beside a page per variant
whose result file exists (``variants/<id>.html``, drawn with its scenery: the folder's runs.json
holds every parameter of the sweep's base set, the variant's record its own values).

Refused, one line and exit 2, with nothing written: a path that is no readable file, a file that
is no result of a run, a result without the plant's link states (the missing columns named),
two runs of snakes with different link counts, an output path the output rules refuse.
"""
from __future__ import annotations

import csv
import json
import os
import sys
import webbrowser
import zipfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cosim.outputs import check_output_paths
from cosim.records import check_input_file
from cosim.results import described, read_result
from fmu_framework.atomic import write_text
from snake_system.viewer import sweep_page, write_page

from .sweep.outputs import finished_record, read_runs, variant_meta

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
    the page's notes: what it drew without, what differs between the runs). A sweep's folder:
    write_sweep_view."""
    if Path(result_path).is_dir():
        if compare:
            raise ValueError(f"--compare {str(compare)!r}: a sweep's page compares its variants itself; "
                             "compare two variants' result files instead")
        return write_sweep_view(result_path, out)
    target = view_path(result_path, out)
    inputs = [result_path] + ([compare] if compare else [])
    check_output_paths({"--out": target}, inputs=inputs, formats={"--out": VIEW_FORMATS})
    runs = [(read_run(result_path), Path(result_path).name)]
    if compare:
        runs.append((read_run(compare), Path(compare).name))
    title = " against ".join(label for _, label in runs)
    return write_page(target, runs, f"snake-cosim view: {title}")


def variant_result(folder: Path, record: dict, runs: dict) -> tuple:
    """(the variant's result with the metadata of its run, None) or (None, why it has none)."""
    found = [folder / "variants" / name for name in record.get("files", {})
             if name.endswith((".csv", ".npz")) and (folder / "variants" / name).is_file()]
    if not found:
        status = record.get("status", "?") + (f": {record['reason']}" if record.get("reason") else "")
        return None, f"no result file in variants/ (status {status})"
    result = read_result(found[0])
    meta = {"warnings": record.get("warnings", [])}
    meta |= variant_meta(runs, record.get("run", ""), record.get("values", {}))
    return described(np.asarray(result), meta), None


def write_sweep_view(folder, out=None) -> tuple:
    """The sweep page of ``folder`` (default ``folder``/sweep.html) and a page per variant with
    a result file; (the path written, notes)."""
    folder = Path(folder)
    summary = folder / "summary.csv"
    if not summary.is_file():
        raise ValueError(f"{str(folder)!r} is a folder without summary.csv: not a sweep's output folder")
    target = Path(out) if out is not None else folder / "sweep.html"
    check_output_paths({"--out": target}, inputs=[summary], formats={"--out": VIEW_FORMATS})
    with open(summary, newline="", encoding="utf-8") as f:
        columns, *rows = list(csv.reader(f))
    runs, pages, missing, notes = read_runs(folder), {}, {}, []
    for row in tqdm(rows, desc="variant pages", unit="page", disable=None, delay=2, leave=False):
        vid = row[columns.index("id")]
        record = finished_record(folder / "variants" / f"{vid}.meta.json") or {"id": vid, "status": "not recorded"}
        result, why = variant_result(folder, record, runs)
        if result is None:
            missing[vid] = why
            continue
        written, _ = write_page(folder / "variants" / f"{vid}.html", [(result, f"variant {vid}")], f"variant {vid}")
        pages[vid] = os.path.relpath(written, target.resolve().parent if target.is_absolute() else target.parent)
    if missing:
        notes.append(f"{len(missing)} of {len(rows)} variants have no result file: their rows open no page")
    text = sweep_page(f"snake-cosim view: the sweep {folder.name}", columns, rows, pages, missing)
    return write_text(target, lambda f: f.write(text)), notes


def create_command_parser(parser):
    """``view``: the HTML viewer of a run."""
    parser.add_argument("result", help="a run's result (CSV or npz, with its .meta.json for the scenery), or "
                                       "a sweep's output folder (its summary, and a page per variant)")
    parser.add_argument("--compare", default=None, help="a second run of the same snake, overlaid")
    parser.add_argument("--out", default=None,
                        help="the page to write (.html; default: beside the result, RESULT.html; for a "
                             "sweep, FOLDER/sweep.html)")
    parser.add_argument("--open", action="store_true", help="open the page in the web browser")
    parser.set_defaults(execute=_execute)


def _execute(args):
    written, notes = write_view(args.result, args.compare, args.out)
    for note in notes:
        print(f"note: {note}")
    print(f"viewer written to {written}")
    if args.open and not webbrowser.open(written.resolve().as_uri()):
        print("warning: no web browser could be started: open the file yourself", file=sys.stderr)
