"""The viewer's page without a browser: what the metadata records of a run (every parameter,
its source, the archive's digest: enough to rerun it bit for bit and to redraw its scene), the
scene it draws (the pegs the plant touched, the path the guidance followed), and the CLI's
refusals (one line, exit 2, nothing written)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from cosim.master import simulate
from cosim.results import read_csv
from cosim.system import archive_digest


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ssp", *map(str, args)], capture_output=True,
                          text=True, timeout=120, **kw)


def refused(proc) -> str:
    """The one error line of a refused command (exit 2, no traceback)."""
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def fmu_parameters(archive) -> dict:
    """{component: {parameter names}} read from the archive's modelDescription.xml files
    themselves (fmpy), not from the master's tables."""
    from fmpy import read_model_description
    from lxml import etree
    with zipfile.ZipFile(archive) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        found = {}
        for component in ssd.iter("{*}Component"):
            fmu = z.open(component.get("source"))
            md = read_model_description(fmu)
            found[component.get("name")] = {v.name for v in md.modelVariables if v.causality == "parameter"}
    return found


def test_the_metadata_resolves_every_parameter_of_every_fmu_with_its_source(obstacle_ssp, tmp_path):
    simulate(obstacle_ssp, "obstacle_aided", {"plant.field_seed": 7}, stop_time=0.1, output=tmp_path / "r.csv")
    meta = json.loads((tmp_path / "r.meta.json").read_text())
    resolved = meta["parameters"]
    assert {c: set(p) for c, p in resolved.items()} == fmu_parameters(obstacle_ssp)
    assert resolved["plant"]["field_seed"] == [7, "override"]
    assert resolved["controller"]["gait_mode"] == [1, "set"]         # the set's contact-aware gait
    sources = {source for params in resolved.values() for _value, source in params.values()}
    assert sources == {"override", "set", "default"}
    assert meta["archive_sha256"] == archive_digest(obstacle_ssp) and meta["ssp"] == str(obstacle_ssp)


def test_a_rerun_from_the_metadata_alone_reproduces_the_csv_bit_for_bit(path_ssp, tmp_path):
    first = tmp_path / "first.csv"
    simulate(path_ssp, "zigzag", {"guidance.corner_radius": 2.5}, step_size=0.02, stop_time=3.0, output=first)
    meta = json.loads(first.with_suffix(".meta.json").read_text())
    assert archive_digest(meta["ssp"]) == meta["archive_sha256"]        # the archive it names
    again = tmp_path / "again.csv"
    simulate(meta["ssp"], meta["parameter_set"], meta["start_values"], step_size=meta["step_size"],
             start_time=meta["start_time"], stop_time=meta["stop_time"], output=again)
    assert again.read_bytes() == first.read_bytes()
    every = {f"{c}.{p}": value for c, params in meta["parameters"].items() for p, (value, _s) in params.items()}
    assert every["guidance.corner_radius"] == 2.5


def test_the_scene_holds_the_pegs_the_plant_touched(gait_runs):
    """Every link that feels a peg's force is within reach of a peg of the scene: the drawn
    field is the one the plant simulated (not a second guess of its generator)."""
    from snake_system.scene import scene_of
    r = read_csv(gait_runs["contact"])
    scene = scene_of(r.meta)
    pegs = np.array(scene["pegs"])
    assert len(pegs) > 50
    n, touched = scene["links"], 0
    for i in range(1, n + 1):
        force = np.hypot(r[f"plant.contact_force_n[{i}]"], r[f"plant.contact_force_t[{i}]"]) \
            if f"plant.contact_force_t[{i}]" in r.names else np.abs(r[f"plant.contact_force_n[{i}]"])
        rows = np.flatnonzero(force > 1e-9)
        touched += len(rows)
        x, y = r[f"plant.x[{i}]"][rows], r[f"plant.y[{i}]"][rows]
        gap = np.hypot(x[:, None] - pegs[:, 0], y[:, None] - pegs[:, 1]) - pegs[:, 2]
        reach = scene["half_lengths"][i - 1] + scene["body_radius"] + 1e-9
        assert np.all(gap.min(axis=1) <= reach), f"link {i} pushed by no peg of the scene"
    assert touched > 0


def test_the_scene_draws_the_filleted_path_the_guidance_follows(path_ssp):
    """At each inner corner of the zigzag the drawn path passes the waypoint at the fillet's
    distance R (1 / sin(beta / 2) - 1), beta the angle between the legs: not through it. The
    arc is drawn as chords of 1 / ARC_POINTS_PER_RADIAN rad, each within R (1 - cos(delta / 2))
    of the arc."""
    from snake_system.scene import ARC_POINTS_PER_RADIAN, scene_of
    radius = 2.0
    r = simulate(path_ssp, "zigzag", {"guidance.corner_radius": radius}, stop_time=0.1)
    path = scene_of(r.meta)["path"]
    points, waypoints = np.array(path["points"]), np.array(path["waypoints"])
    for a, b, c in zip(waypoints, waypoints[1:], waypoints[2:]):
        u, w = a - b, c - b
        beta = math.acos(np.dot(u, w) / np.linalg.norm(u) / np.linalg.norm(w))
        sag = radius * (1 - math.cos(0.5 / ARC_POINTS_PER_RADIAN))
        assert distance_to_polyline(b, points) == pytest.approx(radius * (1 / math.sin(beta / 2) - 1), abs=sag + 1e-9)


def distance_to_polyline(p, points) -> float:
    """The distance from point ``p`` to the polyline through ``points``."""
    a, b = points[:-1], points[1:]
    d = b - a
    length2 = np.maximum((d * d).sum(axis=1), 1e-300)
    s = np.clip(((p - a) * d).sum(axis=1) / length2, 0.0, 1.0)
    return float(np.hypot(*(a + s[:, None] * d - p).T).min())


def test_a_result_without_metadata_is_drawn_without_scenery_and_says_so(gait_runs, tmp_path):
    csv = tmp_path / "bare.csv"
    csv.write_bytes(gait_runs["contact"].read_bytes())
    proc = cli("view", csv)
    assert proc.returncode == 0, proc.stderr
    assert "drawn without scenery" in proc.stdout and (tmp_path / "bare.html").exists()
    assert "drawn without scenery" in (tmp_path / "bare.html").read_text()


def test_the_link_half_lengths_are_recovered_from_the_link_states_alone(gait_runs):
    """Without metadata the body is drawn to the lengths the joint constraints (eq. (3)) give."""
    from snake_system.viewer import inferred_half_lengths
    r = read_csv(gait_runs["contact"])
    np.testing.assert_allclose(inferred_half_lengths(r, 5 if len(r.link_half_lengths) == 5 else
                                                     len(r.link_half_lengths)), r.link_half_lengths, atol=1e-9)


def _without_last_link(source, target):
    r = read_csv(source)
    n = len(r.link_half_lengths)
    keep = [c for c in r.names if not c.endswith(f"[{n}]")]
    header = ",".join(["time"] + [c for c in keep if c != "time"])
    data = np.column_stack([r["time"]] + [r[c] for c in keep if c != "time"])
    np.savetxt(target, data, delimiter=",", header=header, comments="", fmt="%.17g")


def _refusal_case(case, contact, folder):
    """(make the input, the command's arguments, what its error line says) of a case."""
    other = folder / "a.csv"
    return {
        "no link states": (lambda: other.write_text("time,plant.v\n0,1\n0.1,1\n"), ["view", other],
                           "plant.x[1], plant.y[1], plant.theta[1]"),
        "a missing link state": (lambda: other.write_text("time,plant.x[1],plant.theta[1]\n0,1,0\n"),
                                 ["view", other], "lacks the columns plant.y[1]"),
        "not a result": (lambda: other.write_text("hello\n"), ["view", other], "is not a result of a run"),
        "metadata not JSON": (lambda: (other.write_bytes(contact.read_bytes()),
                                       other.with_suffix(".meta.json").write_text("{")),
                              ["view", other], "is not JSON"),
        "different snakes": (lambda: _without_last_link(contact, other), ["view", contact, "--compare", other],
                             "--compare takes runs of the same snake"),
        "out over the input": (lambda: None, ["view", contact, "--out", contact], "--out"),
        "out not html": (lambda: None, ["view", contact, "--out", folder / "page.png"], "--out"),
        "no such result": (lambda: None, ["view", folder / "absent.csv"], "does not exist"),
    }[case]


@pytest.mark.parametrize("case", ["no link states", "a missing link state", "not a result", "metadata not JSON",
                                  "different snakes", "out over the input", "out not html", "no such result"])
def test_what_the_viewer_cannot_draw_is_refused_in_one_line_with_nothing_written(case, gait_runs, tmp_path):
    contact = tmp_path / "contact.csv"
    contact.write_bytes(gait_runs["contact"].read_bytes())
    contact.with_suffix(".meta.json").write_bytes(gait_runs["contact"].with_suffix(".meta.json").read_bytes())
    make, argv, expected = _refusal_case(case, contact, tmp_path)
    make()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert expected in refused(cli(*argv))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_run_view_writes_the_page_beside_the_result_and_names_every_file(obstacle_ssp, tmp_path):
    out = tmp_path / "r.csv"
    proc = cli("run", obstacle_ssp, "--stop", "1", "--out", out, "--view", "--plot", tmp_path / "r.png")
    assert proc.returncode == 0, proc.stderr
    for name in ("r.csv", "r.meta.json", "r.png", "r.html"):
        assert (tmp_path / name).is_file() and str(tmp_path / name) in proc.stdout
    assert "nothing written" not in proc.stdout


def test_run_view_without_a_result_file_is_refused_before_the_run(obstacle_ssp, tmp_path):
    assert "--view writes the viewer beside the result" in refused(cli("run", obstacle_ssp, "--stop", "1", "--view"))


def test_no_name_in_a_run_can_end_the_pages_script(gait_runs, tmp_path):
    """A column and a file named with </script>, quotes and a line separator reach the page only
    as escaped JSON and HTML: the page holds exactly its own two scripts."""
    from snake_system.viewer import page
    r = read_csv(gait_runs["contact"])
    hostile = "</script><script>window.pwned=1</script>\"'\u2028"
    names = list(r.dtype.names)
    renamed = r.copy()
    renamed.dtype.names = names[:-1] + [hostile]
    text, _notes = page([(renamed, hostile + ".csv")], hostile)
    assert text.count("</script>") == 2 and text.lower().count("<script") == 2
    opening = '<script type="application/json" id="viewer-data">'
    data = text[text.index(opening) + len(opening):text.index("</script>")]
    assert "\u2028" not in data and "<" not in data
    assert hostile in json.loads(data)["runs"][0]["columns"]


def test_a_sweep_records_its_base_sets_parameters_once_and_each_variant_its_own_values(obstacle_ssp, tmp_path):
    """runs.json holds what simulate() resolves on the base set; a variant's record names that
    entry and keeps its values only; the two give the parameters simulate() resolves for the
    variant itself (so its page draws its own field)."""
    from studies.sweep import run_sweep
    from studies.sweep.outputs import read_runs, variant_meta
    rows = run_sweep(obstacle_ssp, [{"plant.field_seed": 3}, {"plant.field_seed": 4, "plant.c_t": 0.5}], tmp_path,
                     base_set="obstacle_aided", workers=1, progress=False)
    runs = read_runs(tmp_path)
    (key, entry), = runs.items()
    assert entry["parameters"] == simulate(obstacle_ssp, "obstacle_aided", stop_time=0.01).meta["parameters"]
    for row in rows:
        record = json.loads((tmp_path / "variants" / f"{row['id']}.meta.json").read_text())
        assert record["run"] == key and "parameters" not in record
        values = {k: v for k, v in record["values"].items()}
        mine = simulate(obstacle_ssp, "obstacle_aided", obstacle_ssp_values(obstacle_ssp, values), stop_time=0.01)
        assert variant_meta(runs, key, values)["parameters"] == mine.meta["parameters"]


def obstacle_ssp_values(ssp, values):
    from cosim.system import as_system
    return as_system(ssp).resolve(values)


def test_viewing_a_sweep_writes_its_page_and_a_page_per_variant_with_a_result(obstacle_ssp, tmp_path):
    from studies.sweep import run_sweep
    from tests.helpers import page_data
    rows = run_sweep(obstacle_ssp, [{"plant.field_seed": s, "stop_time": 1.0} for s in (5, 6, 7)], tmp_path,
                     base_set="obstacle_aided", workers=1, progress=False)
    gone = rows[2]["id"]
    (tmp_path / "variants" / f"{gone}.csv").unlink()
    proc = cli("view", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "1 of 3 variants have no result file" in proc.stdout
    data = page_data(tmp_path / "sweep.html")
    assert set(data["pages"]) == {rows[0]["id"], rows[1]["id"]} and "no result file" in data["missing"][gone]
    from studies.obstacles import field_pegs
    for row, seed in zip(rows[:2], (5, 6)):
        page = page_data(tmp_path / data["pages"][row["id"]])
        assert page["runs"][0]["scene"]["pegs"] == [list(p) for p in field_pegs(obstacle_ssp, seed)]


def test_the_csv_time_column_is_the_shortest_decimal_that_reads_back(ssp_path, tmp_path):
    """0.03, not 0.029999999999999999; every other column to 17 digits; all read back exactly."""
    out = tmp_path / "r.csv"
    r = simulate(ssp_path, "closed_loop", stop_time=1.0, output=out)
    cells = [line.split(",", 1)[0] for line in out.read_text().splitlines()[1:]]
    assert cells == [repr(float(t)) for t in r["time"]] and "0.03" in cells
    back = read_csv(out)
    assert all(np.array_equal(back[name], r[name]) for name in r.dtype.names)


@pytest.mark.parametrize("flavour", ["native", "pythonfmu"])
def test_the_progress_hook_is_told_the_time_reached_up_to_the_stop(built, flavour):
    """The C loop (native) and the Python loop (pythonfmu) both tell it, in order, ending at stop."""
    from tests.helpers import flavour_build
    told = []
    simulate(flavour_build(built, flavour)["ssp"], "closed_loop", stop_time=6.0, progress=told.append)
    assert told == sorted(told) and told[-1] == 6.0 and len(told) >= 2


def test_the_progress_bar_shows_on_a_terminal_only(ssp_path, capsys, monkeypatch):
    import io

    from cosim.system import as_system
    from studies.run import progress_bar

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    monkeypatch.setattr("studies.run.PROGRESS_DELAY", 0.0)
    import time
    with progress_bar(as_system(ssp_path), 0.0, 10.0) as told:
        for t in (2.5, 5.0, 10.0):
            time.sleep(0.15)                       # tqdm redraws at most every 0.1 s
            told(t)
    assert "t = 5.0 of 10 s" in screen.getvalue()
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    with progress_bar(as_system(ssp_path), 0.0, 10.0) as told:
        assert told is None


def test_compared_runs_of_other_fields_and_lengths_are_drawn_with_the_difference_stated(obstacle_ssp, tmp_path):
    from cosim.results import read_result
    from snake_system.viewer import page
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    simulate(obstacle_ssp, "obstacle_aided", stop_time=2.0, output=a)
    simulate(obstacle_ssp, "obstacle_aided", {"plant.field_seed": 9}, stop_time=1.0, step_size=0.02, output=b)
    _text, notes = page([(read_result(a), "a"), (read_result(b), "b")], "t")
    assert any("scenes differ (pegs)" in n for n in notes) and any("times differ" in n for n in notes)
