"""The viewer of a snake run: one self-contained HTML page (``snake-cosim view``, ``run --view``,
``SimulationResult.viewer()``) that draws the run's scene on a canvas, to scale, linked to time
plots by one time cursor; ``--compare`` overlays a second run.

The page holds every column of each run exactly (little-endian float64, base64), its scene
(:func:`snake_system.scene.scene_of`, from the run's metadata) and the page's own script and
style (``viewer.js``, inlined): it opens from ``file://`` with no network. Every text from a run
(column and set names, labels) reaches the page as JSON with ``<``, ``>`` and ``&`` escaped, or
as escaped HTML, so that no name can end the script or write markup.
"""
from __future__ import annotations

import base64
import html
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from fmu_framework.atomic import write_text
from fmu_framework.numbers import read_number

from .body import links_in_result
from .scene import scene_of

HERE = Path(__file__).resolve().parent
#: significant digits of the values shown at the cursor (the page holds the doubles themselves)
CURSOR_DIGITS = 6
#: what a result must hold for its body to be drawn, per link i
LINK_STATES = ("plant.x[{i}]", "plant.y[{i}]", "plant.theta[{i}]")


class ViewError(ValueError):
    """A result the viewer cannot draw (the message names the file and what is missing)."""


def link_columns_missing(result: Any, n: int) -> list:
    """The link states (LINK_STATES, i = 1 .. n) and ``time`` that ``result`` lacks."""
    names = set(result.dtype.names or ())
    wanted = ["time", *(c.format(i=i) for i in range(1, n + 1) for c in LINK_STATES)]
    return [c for c in wanted if c not in names]


def check_drawable(result: Any, name: str) -> int:
    """The number of links of ``result`` (from ``name``); ViewError naming the missing columns."""
    n = links_in_result(result)
    if n == 0:
        raise ViewError(f"{name} holds no link states of a snake plant: it needs the columns time, "
                        + ", ".join(c.format(i=1) for c in LINK_STATES) + ", ... (one per link)")
    missing = link_columns_missing(result, n)
    if missing:
        raise ViewError(f"{name} lacks the columns {', '.join(missing)}: the body cannot be drawn")
    return n


def inferred_half_lengths(result: Any, n: int) -> list:
    """The link half lengths l_i from the link states alone (a result without metadata): the
    joint constraints of eq. (3), x_{i+1} - x_i = l_i cos(theta_i) + l_{i+1} cos(theta_{i+1})
    (and in y), over every row, solved by least squares."""
    x = np.column_stack([result[f"plant.x[{i}]"] for i in range(1, n + 1)])
    y = np.column_stack([result[f"plant.y[{i}]"] for i in range(1, n + 1)])
    th = np.column_stack([result[f"plant.theta[{i}]"] for i in range(1, n + 1)])
    rows, rhs = [], []
    for trig, pos in ((np.cos(th), x), (np.sin(th), y)):
        for i in range(n - 1):
            a = np.zeros((len(result), n))
            a[:, i], a[:, i + 1] = trig[:, i], trig[:, i + 1]
            rows.append(a)
            rhs.append(pos[:, i + 1] - pos[:, i])
    if n == 1:
        return [0.5]
    solution = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    return [float(v) for v in solution]


def run_scene(result: Any, n: int, notes: list, label: str) -> dict:
    """The scene of one run: from its metadata, or (without it) its body alone, the link half
    lengths inferred from its link states; what could not be drawn goes to ``notes``."""
    scene = scene_of(result.meta)
    if scene is None:
        notes.append(f"{label}: no metadata (.meta.json) with the run's parameters: drawn without "
                     "scenery (no pegs, patches or path), the link lengths inferred from the link states")
        scene = {"links": n, "half_lengths": inferred_half_lengths(result, n), "body_radius": 0.0,
                 "pegs": [], "patches": [], "slope": [0.0, 0.0], "path": None, "problems": []}
    notes += [f"{label}: {text}" for text in scene.pop("problems")]
    if scene["links"] != n:
        notes.append(f"{label}: its metadata gives {scene['links']} links, its columns {n}: the columns' count drawn")
        scene["links"], scene["half_lengths"] = n, (scene["half_lengths"] + [scene["half_lengths"][-1]] * n)[:n]
    return scene


def encoded(values: Any) -> str:
    """A column as base64 of little-endian float64."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")


def references(result: Any) -> dict:
    """{column name: values}: the set-points the controller received, where the columns do not
    hold them (constants from the run's parameters): v* and xi* (outer loop on), per run."""
    controller = (result.meta or {}).get("parameters", {}).get("controller", {})
    names = set(result.dtype.names)
    value = lambda name: controller.get(name, [math.nan])[0]
    if not controller or value("outer_loop") == 0:
        return {}
    found = {}
    for key, column in (("v_ref", "reference v*"), ("xi_ref", "reference xi*")):
        if f"controller.{key}_in" in names and value("reference_source") == 1:
            continue
        if isinstance(value(key), float) and math.isfinite(value(key)):
            found[column] = np.full(len(result), value(key))
    return found


def run_data(result: Any, label: str, notes: list) -> dict:
    """One run as the page takes it: its columns, units and scene."""
    n = check_drawable(result, label)
    columns = {"time": encoded(result["time"])}
    columns |= {name: encoded(result[name]) for name in result.dtype.names if name != "time"}
    columns |= {name: encoded(values) for name, values in references(result).items()}
    units = dict((result.meta or {}).get("units", {}))
    return {"label": label, "columns": columns, "units": units, "scene": run_scene(result, n, notes, label)}


def default_plots(result: Any, scene: dict) -> list:
    """The plots the page opens with: speed against v*, heading against xi*, joint angles
    against their references, joint torques and (where its ``scene`` has pegs) contact forces."""
    names = set(result.dtype.names) | set(references(result))
    have = lambda cols: [c for c in cols if c["column"] in names]
    n = links_in_result(result)
    joints = range(1, n)
    plots = [
        {"title": "forward speed v and v*", "unit": "m/s",
         "series": have([{"column": "plant.v", "label": "v"},
                         {"column": "controller.v_ref_in", "label": "v*", "reference": True},
                         {"column": "reference v*", "label": "v*", "reference": True}])},
        {"title": "heading xi and xi*", "unit": "rad",
         "series": have([{"column": "plant.xi", "label": "xi"},
                         {"column": "controller.xi_ref_in", "label": "xi*", "reference": True},
                         {"column": "reference xi*", "label": "xi*", "reference": True}])},
        {"title": "joint angles phi_i (dashed: phi*_i)", "unit": "rad",
         "series": have([{"column": f"plant.phi[{i}]", "label": f"phi{i}"} for i in joints]
                        + [{"column": f"controller.phi_ref[{i}]", "label": f"phi*{i}", "reference": True}
                           for i in joints])},
        {"title": "joint torques u_i", "unit": "N m",
         "series": have([{"column": f"controller.u[{i}]", "label": f"u{i}"} for i in joints])
         or have([{"column": f"plant.u[{i}]", "label": f"u{i}"} for i in joints])},
        {"title": "contact forces on the links (normal)", "unit": "N",
         "series": have([{"column": f"plant.contact_force_n[{i}]", "label": f"F{i}"} for i in range(1, n + 1)])},
    ]
    if not scene["pegs"]:
        plots.pop()
    return [p for p in plots if p["series"]]


def scene_differences(a: dict, b: dict) -> list:
    """What differs between two runs' scenes, in words (empty where they are one scene)."""
    said = []
    for key, what in (("pegs", "pegs"), ("patches", "patches"), ("path", "paths"), ("slope", "slopes"),
                      ("half_lengths", "link lengths")):
        if a.get(key) != b.get(key):
            said.append(what)
    return said


def page(results: list, title: str) -> tuple:
    """The HTML page of ``results`` ([(result, label)]; the first is the main run, its scenery
    is drawn, a second is compared with it) and its notes (what it could not draw, what differs
    between the runs), which the page shows too: (text, notes)."""
    notes: list = []
    runs = [run_data(result, label, notes) for result, label in results]
    if len(runs) == 2:
        (ra, la), (rb, lb) = results
        if links_in_result(ra) != links_in_result(rb):
            raise ViewError(f"{lb} has {links_in_result(rb)} links and {la} {links_in_result(ra)}: "
                            "--compare takes runs of the same snake")
        differ = scene_differences(runs[0]["scene"], runs[1]["scene"])
        if differ:
            notes.append(f"the runs' scenes differ ({', '.join(differ)}): the scenery drawn is {la}'s")
        if not np.array_equal(ra["time"], rb["time"]):
            notes.append(f"the runs' times differ ({ra['time'][-1]:g} s against {rb['time'][-1]:g} s, "
                         "or their steps): each is drawn at its last sample at or before the cursor")
    data = {"runs": runs, "plots": default_plots(results[0][0], runs[0]["scene"]), "digits": CURSOR_DIGITS}
    text = PAGE.format(title=html.escape(title), notes="".join(f"<li>{html.escape(n)}</li>" for n in notes),
                       style=(HERE / "viewer.css").read_text(), data=script_json(data),
                       script=(HERE / "viewer.js").read_text())
    return text, notes


def script_json(data: Any) -> str:
    """JSON that cannot end the <script> it stands in (no <, > or &; no line separators)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    for char, escape in (("<", "\\u003c"), (">", "\\u003e"), ("&", "\\u0026"),
                         ("\u2028", "\\u2028"), ("\u2029", "\\u2029")):
        text = text.replace(char, escape)
    return text


def write_page(path: str | os.PathLike, results: list, title: str) -> tuple:
    """Write the page atomically (built first: a refused result writes nothing); (the path
    written, the page's notes)."""
    text, notes = page(results, title)
    return write_text(path, lambda f: f.write(text)), notes


class Page:
    """A page shown inline in a Jupyter notebook (an iframe of the page itself)."""

    def __init__(self, text: str):
        self.text = text

    def _repr_html_(self) -> str:
        return (f'<iframe srcdoc="{html.escape(self.text, quote=True)}" style="width:100%;height:720px;'
                'border:1px solid #ddd"></iframe>')

    def save(self, path: str | os.PathLike) -> Path:
        """Write the page to ``path`` (atomically)."""
        return write_text(path, lambda f: f.write(self.text))


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title}</title>
<style>{style}</style></head>
<body>
<header><h1>{title}</h1><ul id="notes">{notes}</ul></header>
<main>
<section id="left">
<canvas id="scene" width="760" height="560"></canvas>
<div id="controls">
<button id="play">play</button><button id="back" title="one frame back (left arrow)">&#9664;</button>
<button id="forward" title="one frame on (right arrow)">&#9654;</button>
<label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option>
<option>2</option><option>4</option><option>8</option></select>&times;</label>
<span id="clock"></span>
<label><input type="checkbox" id="follow"> follow the snake</label>
<button id="fit">whole run</button><button id="png">save frame as PNG</button>
<input type="range" id="slider" min="0" value="0" step="1">
<p class="help">space: play / pause; arrows: step a frame; wheel: zoom; drag: pan;
click or hover a plot: go to its time</p>
</div>
</section>
<section id="right">
<div id="plots"></div>
<input type="text" id="add" list="columns" placeholder="add a plot of a column...">
<datalist id="columns"></datalist>
</section>
</main>
<script type="application/json" id="viewer-data">{data}</script>
<script>{script}</script>
</body></html>
"""


#: the scatter's y axis a sweep's page opens with (the first numeric column is its x)
SWEEP_DEFAULT_Y = "mean_v"


def sweep_page(title: str, columns: list, rows: list, pages: dict, missing: dict) -> str:
    """The page of a sweep: its summary (``columns``, ``rows`` of texts) as a sortable table
    and a scatter of two numeric columns; a click on a variant opens ``pages[id]`` (a path
    relative to the page) or shows ``missing[id]`` (why it has no page)."""
    numeric = [c for c, name in enumerate(columns) if name != "id" and any(_is_finite_number(r[c]) for r in rows)]
    y = [k for k, c in enumerate(numeric) if columns[c] == SWEEP_DEFAULT_Y] or [min(1, len(numeric) - 1)]
    data = {"columns": columns, "rows": rows, "numeric": numeric, "pages": pages, "missing": missing,
            "axes": [0, y[0]]}
    return SWEEP_PAGE.format(title=html.escape(title), style=(HERE / "viewer.css").read_text(),
                             data=script_json(data), script=(HERE / "sweep.js").read_text())


def _is_finite_number(text: str) -> bool:
    """Whether a summary cell is a finite number by the project's one grammar."""
    try:
        read_number(text, finite=True)
    except ValueError:
        return False
    return True


SWEEP_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title}</title>
<style>{style}</style></head>
<body class="sweep">
<header><h1>{title}</h1>
<p class="help">click a column's heading to sort by it; click a row or a point to open that variant's run</p>
<p id="message"></p></header>
<section id="plot">
<label>x <select id="x"></select></label> <label>y <select id="y"></select></label><br>
<canvas id="scatter" width="640" height="420"></canvas>
</section>
<table id="summary"><thead id="head"></thead><tbody id="body"></tbody></table>
<script type="application/json" id="sweep-data">{data}</script>
<script>{script}</script>
</body></html>
"""
