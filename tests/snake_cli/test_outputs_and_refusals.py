"""Runs, sweeps and their outputs under hostile input: each case ends in one line and exit 2,
or is made right; no result is lost or overwritten; nothing temporary is left behind.
CLI cases run in subprocesses (a crash would show as a signal, not as a failed assert)."""
from __future__ import annotations

import io
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.results import read_csv
from studies.sweep import MAX_VARIANTS, Progress, locked_folder, plan_variants, run_sweep

from .test_hostile_input import cli, one_error_line

pytestmark = pytest.mark.slow

FMPY = str(Path(sys.executable).with_name("fmpy"))


def fmpy_simulate(*args, **kw):
    return subprocess.run([FMPY, "simulate", *map(str, args)], capture_output=True, text=True,
                          timeout=120, **kw)


def summary_rows(path) -> list[dict]:
    import csv
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------------------- 1-3 tracebacks
# (1, the TOML list, with the other sweep files under 13)
@pytest.mark.parametrize("values", [
    ["plant.lattice_spacing=1", "plant.lattice_x_min=-1e308", "plant.lattice_x_max=1e308"],
    ["plant.lattice_spacing=1e-320", "plant.lattice_x_max=10"],
])
def test_a_lattice_whose_count_overflows_is_refused_by_name(ssp_path, values):
    proc = cli("run", ssp_path, *[x for v in values for x in ("-v", v)])
    line = one_error_line(proc)
    assert "gives infinitely many pegs: at most 4096" in line and "lattice_spacing=" in line
    assert "internal error" not in line and "OverflowError" not in proc.stderr


def _limited_memory():
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2 ** 30, 3 * 2 ** 30))


def test_a_huge_grid_is_refused_from_its_count_under_a_memory_limit(ssp_path, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ssp", "sweep", str(ssp_path), "--grid",
                           "alpha=1:2:100000000", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120, preexec_fn=_limited_memory)
    line = one_error_line(proc)
    assert "100000000 points, at most 100000 variants" in line and "--max-variants" in line
    many = [x for axis in ("alpha", "beta", "Kp_v", "Kp_xi", "omega0", "v_ref")
            for x in ("--grid", f"{axis}=1:2:3")] + ["--grid", "T_f=0.01:0.02:1000"]
    proc = cli("sweep", ssp_path, *many, "--stop", "0.01", "--out", tmp_path / "p")
    assert "the sweep would have 729000 variants (3 alpha x 3 beta x 3 Kp_v x 3 Kp_xi x 3 omega0 " \
           "x 3 v_ref x 1000 T_f): at most 100000" in one_error_line(proc)
    assert not (tmp_path / "p").exists()                    # refused before anything was made


# ----------------------------------------------------------------------------- 4-8 silently wrong
def test_outputs_never_overwrite_the_archive_or_each_other(ssp_path, tmp_path):
    archive = tmp_path / "x.ssp"
    shutil.copy(ssp_path, archive)
    before = archive.read_bytes()
    assert "--out " + repr(str(archive)) + " would overwrite the input" in one_error_line(
        cli("run", archive, "--out", archive))
    assert archive.read_bytes() == before
    csv = tmp_path / "r.csv"
    for plot, same_as in ((csv, "--out"), (tmp_path / "r.meta.json", "--out (its metadata)")):
        line = one_error_line(cli("run", archive, "--stop", "0.1", "--out", csv, "--plot", plot))
        assert f"--plot {str(plot)!r} is the same file as {same_as}" in line
    assert not csv.exists()                                  # refused before the run


def test_resume_after_a_rebuild_runs_the_variants_anew(ssp_path, numpy_built, tmp_path):
    archive = tmp_path / "a.ssp"
    shutil.copy(ssp_path, archive)
    variants = [{"alpha": 0.4, "stop_time": 0.2}]
    first = run_sweep(archive, variants, tmp_path / "o", base_set="straight_gait", workers=1,
                      progress=False)
    shutil.copy(numpy_built["ssp"], archive)             # same path, other content
    second = run_sweep(archive, variants, tmp_path / "o", base_set="straight_gait", workers=1,
                       progress=False)
    assert first[0]["id"] != second[0]["id"]
    assert len(list((tmp_path / "o" / "variants").glob("*.meta.json"))) == 2


def test_sweeps_into_one_folder_are_all_summarised_and_never_run_at_once(ssp_path, tmp_path):
    out = tmp_path / "o"
    for alphas in ("0.3,0.4", "0.5,0.6,0.7"):
        proc = cli("sweep", ssp_path, "--set", "straight_gait", "--grid", f"alpha={alphas}",
                   "--stop", "0.2", "--out", out, "--workers", "1", "--no-progress")
        assert proc.returncode == 0, proc.stderr
    rows = summary_rows(out / "summary.csv")
    assert sorted(float(r["controller.alpha"]) for r in rows) == [0.3, 0.4, 0.5, 0.6, 0.7]
    assert len(rows) == len(list((out / "variants").glob("*.meta.json"))) == 5
    with locked_folder(out):                   # a sweep holding the folder
        line = one_error_line(cli("sweep", ssp_path, "--grid", "alpha=0.8", "--stop", "0.2",
                                  "--out", out))
    assert f"output folder {str(out)!r} is in use by another sweep (process {os.getpid()})" in line


def test_heading_error_is_measured_against_the_reference_the_controller_received(path_ssp, tmp_path):
    rows = run_sweep(path_ssp, [{"guidance.lookahead": 3.0, "stop_time": 10.0}], tmp_path,
                     base_set="circle", workers=1, progress=False)
    r = read_csv(tmp_path / "variants" / f"{rows[0]['id']}.csv")
    expected = math.remainder(r["plant.xi"][-1] - r["controller.xi_ref_in"][-1], 2 * math.pi)
    assert rows[0]["final_heading_error"] == pytest.approx(expected, abs=1e-12)
    assert abs(expected - math.remainder(r["plant.xi"][-1] - math.pi / 4, 2 * math.pi)) > 0.1


def test_the_plot_of_a_path_following_run_shows_the_guidance_reference(path_ssp, tmp_path):
    from cosim.master import simulate
    from cosim.system import cached_system
    from snake_system.scene import scene_of
    from studies.parameters import received_references
    system = cached_system(path_ssp)
    r = simulate(path_ssp, "zigzag", stop_time=2.0)
    refs = received_references(r, system, "zigzag", {})
    np.testing.assert_array_equal(refs["xi_ref"], r["controller.xi_ref_in"])
    path = scene_of(r.meta)["path"]                  # the path the plot draws, from the run's metadata
    assert path["waypoints"] == [[0, 0], [20, 10], [40, -10], [60, 10], [80, -10]]
    png = tmp_path / "z.png"
    proc = cli("run", path_ssp, "--set", "zigzag", "--stop", "2", "--plot", png)
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args,message", [
    (["-v", "v_ref=0.5", "-v", "controller.v_ref=0.7"],
     "parameter controller.v_ref='0.7' sets controller.v_ref again (given already as v_ref='0.5')"),
    (["-v", "v_ref=0.5", "-v", "v_ref=0.7"],
     "argument --start-value/-v: v_ref is given twice ('v_ref=0.5' and 'v_ref=0.7')"),
])
def test_a_value_given_twice_is_refused(ssp_path, args, message):
    assert message in one_error_line(cli("run", ssp_path, "--stop", "0.1", *args))


def test_unconnected_set_point_inputs_start_at_their_declared_values(ssp_path):
    """reference_source = 1 with nothing connected: the inputs keep their start values v_ref_in
    = 1, xi_ref_in = pi/4, the closed_loop set's own set-points, so the run is that run."""
    from cosim.master import simulate
    a = simulate(ssp_path, "closed_loop", stop_time=5.0)
    b = simulate(ssp_path, "closed_loop", {"controller.reference_source": 1}, stop_time=5.0)
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name])


def test_a_set_point_that_the_guidance_overrides_is_refused(path_ssp, tmp_path):
    line = one_error_line(cli("run", path_ssp, "-v", "controller.v_ref=0.2"))
    assert "controller.v_ref='0.2' would have no effect: reference_source = 1" in line
    line = one_error_line(cli("sweep", path_ssp, "--grid", "xi_ref=0.1,0.2", "--out", tmp_path))
    assert "controller.xi_ref=0.1 would have no effect" in line
    line = one_error_line(cli("run", path_ssp, "--set", "circle", "-v", "guidance.wp_x[2]=5"))
    assert "guidance.wp_x[2]='5' would have no effect: path_type = 1 (circle)" in line


# ----------------------------------------------------------------------------- 9 hang
def test_planning_many_variants_is_one_pass_with_progress_from_the_start(ssp_path):
    from cosim.system import cached_system
    system = cached_system(ssp_path)
    variants = [{"alpha": 0.3 + 1e-4 * (k % 5000), "stop_time": 0.01} for k in range(20000)]
    stream = io.StringIO()
    bar = Progress(len(variants), stream=stream, label="preparing variants")
    assert stream.getvalue() == "preparing variants: 0/20000"       # before any work
    qualified, ids, distinct = plan_variants(system, variants, "closed_loop", progress=bar)
    assert len(ids) == 20000 and len(distinct) == 5000 and "20000/20000" in stream.getvalue()
    with pytest.raises(ValueError, match=f"20000 variants: at most {MAX_VARIANTS // 10}"):
        plan_variants(system, variants, "closed_loop", max_variants=MAX_VARIANTS // 10)


# ----------------------------------------------------------------------------- 10-12 messages
@pytest.mark.parametrize("fmu,values", [
    ("plant", ["friction_law", "7"]),
    ("plant", ["m[1]", "-1"]),
    ("plant", ["lattice_spacing", "1e-320", "lattice_x_max", "10"]),
    ("plant", ["patch_count", "1", "patch_x_min[1]", "2", "patch_x_max[1]", "1"]),
    ("guidance", ["wp_x[2]", "0"]),        # equals waypoint 1
    ("controller", ["Kp_phi", "nan"]),
])
def test_fmpy_simulate_exits_non_zero_for_a_refused_start_value(built, fmu, values):
    proc = fmpy_simulate(built[fmu], "--start-values", *values)
    assert proc.returncode != 0
    assert "fmi2ExitInitializationMode failed with status 3 (error)" in proc.stderr \
        or "fmi2Set" in proc.stderr, proc.stderr[-500:]


@pytest.mark.parametrize("fmu", ["plant", "controller", "guidance"])
def test_every_fmu_runs_with_its_default_start_values(built, fmu, tmp_path):
    out = tmp_path / "r.csv"
    proc = fmpy_simulate(built[fmu], "--output-file", out)
    assert proc.returncode == 0, proc.stderr[-800:]
    rows = out.read_text().splitlines()
    assert len(rows) > 100 and "nan" not in out.read_text().lower()


def test_huge_waypoints_and_a_denormal_mass_are_named_without_numpy_warnings(ssp_path, path_ssp):
    proc = cli("run", path_ssp, "-v", "guidance.wp_x[1]=-1e308", "-v", "guidance.wp_x[2]=1e308")
    line = one_error_line(proc)
    assert line.startswith("error: guidance: fmi2ExitInitializationMode failed (error): [guidance] "
                           "waypoints 1 (-1e+308, ") and "the segment between them is inf m long" in line
    assert "RuntimeWarning" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    proc = cli("run", ssp_path, "-v", "plant.m=1e-320", "--stop", "1")
    assert "m[1]=1e-320, l[1]=1.0 are invalid" in one_error_line(proc)
    assert "RuntimeWarning" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_sweep_file_with_a_bom_works(tmp_path):
    from studies.sweep import read_variants_file
    bom = tmp_path / "bom.csv"
    bom.write_bytes("alpha,stop_time\n0.4,0.1\n".encode("utf-8-sig"))
    assert read_variants_file(bom) == [{"alpha": 0.4, "stop_time": 0.1}]


@pytest.mark.parametrize("name,data,message", [
    ("t.toml", b"[[variant]]\nalpha=[0.4,0.5]\n",
     ", variant 1: alpha = [0.4, 0.5] is not a finite number or true/false"),
    ("s.toml", b'[[variant]]\nalpha = "abc"\n', ", variant 1: alpha = 'abc' is not a finite number"),
    ("short.csv", b"alpha,beta\n0.4\n", ", line 2: 1 values for 2 columns (alpha, beta)"),
    ("wide.csv", "alpha\n0.4\n".encode("utf-16"), ": the file is UTF-16 text; save it as UTF-8"),
])
def test_a_bad_sweep_file_is_one_line_naming_the_file(ssp_path, tmp_path, name, data, message):
    path = tmp_path / name
    path.write_bytes(data)
    line = one_error_line(cli("sweep", ssp_path, "--file", path, "--out", tmp_path / "o"))
    assert line.startswith(f"error: {path}{message}"), line


def test_an_ssd_step_that_is_not_a_number_is_named(ssp_path, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp_path) as z, zipfile.ZipFile(bad, "w") as out:
        for item in z.infolist():
            data = z.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                start = text.index('baseStepSize="') + len('baseStepSize="')
                data = (text[:start] + "abc" + text[text.index('"', start):]).encode()
            out.writestr(item, data)
    assert f"{str(bad)!r}: SystemStructure.ssd FixedStepAlgorithm baseStepSize='abc' is not a " \
           "number" in one_error_line(cli("run", bad))


# ----------------------------------------------------------------------------- 14 archive, sets
def test_help_describes_any_archive_and_the_builds_outputs():
    assert "SSP archive to run (build/system.ssp, build/path_following.ssp)" in " ".join(
        cli("run", "-h").stdout.split())
    sweep_help = " ".join(cli("sweep", "-h").stdout.split())
    assert "default: its default set" in sweep_help and "path of system.ssp" not in sweep_help
    for text in (cli("-h").stdout, cli("build", "-h").stdout):
        text = " ".join(text.split())
        assert "guidance FMUs" in text and "path_following.ssp" in text


def test_the_sweeps_base_set_defaults_to_the_archives_default(path_ssp, tmp_path):
    proc = cli("sweep", path_ssp, "--grid", "guidance.lookahead=4", "--stop", "0.2", "--out",
               tmp_path, "--workers", "1", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert [r["base_set"] for r in summary_rows(tmp_path / "summary.csv")] == ["line"]


def test_cross_tool_fails_when_no_tool_could_run(ssp_path, monkeypatch, capsys):
    """A set the archive lacks is refused before any tool runs (naming the archive's); a
    comparison where every tool fails exits 2 (a runner that always fails, registered here)."""
    proc = cli("cross-tool", ssp_path, "--set", "no_such_set", "--tool", "master")
    line = one_error_line(proc)
    assert "parameter set 'no_such_set' is not in" in line and "closed_loop" in line
    from snake_cli.main import main
    from snake_system.runners import RUNNERS, Runner

    def fail(*_args):
        raise RuntimeError("this tool always fails")
    monkeypatch.setitem(RUNNERS, "broken", Runner("broken", "always fails", "gauss-seidel", fail))
    assert main(["cross-tool", str(ssp_path), "--set", "straight_gait", "--tool", "broken"]) == 2
    out, err = capsys.readouterr()
    assert "could not run" in out and "no tool could run" in err


def test_paper_reports_every_file_it_built(tmp_path):
    proc = cli("paper", "--out-dir", tmp_path)
    assert proc.returncode == 0, proc.stderr[-800:]
    built = proc.stdout.splitlines()[0]
    for name in ("SnakePlant.fmu", "SnakeController.fmu", "SnakeGuidance.fmu", "SnakeRobot.fmu",
                 "system.ssp", "SnakePathFollowing.fmu", "path_following.ssp"):
        assert str(tmp_path / name) in built


# ----------------------------------------------------------------------------- 15-17
def test_timed_out_variants_rerun_only_when_asked(ssp_path, tmp_path):
    args = ["sweep", ssp_path, "--set", "straight_gait", "--grid", "alpha=0.4", "--stop", "20",
            "--out", tmp_path, "--workers", "1", "--no-progress"]
    first = cli(*args, "--time-limit", "0.001")           # no variant succeeded: exit 2, the summary kept
    line = one_error_line(first)
    assert "no variant succeeded: all 1 failed or timed out" in line and "--retry-failed runs them again" in line
    again = cli(*args)
    assert "1 found done in the folder, not run again" in one_error_line(again)
    assert summary_rows(tmp_path / "summary.csv")[0]["status"] == "timeout", again.stderr
    retried = cli(*args, "--retry-failed")
    assert "1 variants, 0 failed" in retried.stdout, retried.stderr
    row = summary_rows(tmp_path / "summary.csv")[0]
    assert row["status"] == "ok" and row["retried_after"] == "timeout"


def test_a_plot_that_cannot_be_written_is_refused_before_the_run(ssp_path, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    plot = blocker / "p.png"
    t0 = time.perf_counter()
    line = one_error_line(cli("run", ssp_path, "--out", tmp_path / "r.csv", "--plot", plot))
    assert f"--plot {str(plot)!r} cannot be written: {str(blocker)!r} is not a writable folder" in line
    assert not (tmp_path / "r.csv").exists() and time.perf_counter() - t0 < 60


#: the CLI run in a child that reports, at exit, the peak memory of its own program: VmHWM of
#: /proc/self/status (ru_maxrss would count the forking test worker's pages before exec)
PEAK_AT_EXIT = ("import atexit, runpy, sys\n"
                "atexit.register(lambda: print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0],"
                " file=sys.stderr))\n"
                "sys.argv = ['ssp', *sys.argv[1:]]\n"
                "runpy.run_module('ssp', run_name='__main__')\n")


def test_a_too_long_run_is_refused_before_allocating(ssp_path):
    proc = subprocess.run([sys.executable, "-c", PEAK_AT_EXIT, "run", str(ssp_path), "--stop", "1e6"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "the result would take" in proc.stderr
    peak = int(proc.stderr.split("VmHWM:")[1].split()[0])
    assert peak < 400 * 1024                     # kB; the time grid alone took 800 MB


# ----------------------------------------------------------------------------- 18 leftovers
def test_resume_removes_the_part_files_of_a_killed_sweep(ssp_path, tmp_path):
    vdir = tmp_path / "variants"
    vdir.mkdir(parents=True)
    left = vdir / ".0123456789ab.csv.abcd.part"
    left.write_text("half")
    run_sweep(ssp_path, [{"alpha": 0.4, "stop_time": 0.1}], tmp_path, workers=1, progress=False)
    assert not list(vdir.glob(".*.part"))


def test_sigterm_leaves_a_summary_of_what_finished_and_no_temporary_file(ssp_path, tmp_path):
    temp = tmp_path / "tmp"
    temp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "ssp", "sweep", str(ssp_path), "--grid",
                             "alpha=0.3:0.6:40", "--set", "straight_gait", "--out", str(tmp_path / "o"),
                             "--workers", "2", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(temp)})
    tmp_path = tmp_path / "o"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((tmp_path / "variants").glob("*.meta.json"))) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    finished = len(list((tmp_path / "variants").glob("*.meta.json")))
    assert 2 <= finished < 40
    assert len(summary_rows(tmp_path / "summary.csv")) == finished
    assert list(temp.iterdir()) == []          # the killed workers' unpacked FMUs too


def test_dask_workers_remove_their_copies_of_the_archive(ssp_path, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    pattern = "snake_sweep_*.ssp"
    before = set(Path(tempfile.gettempdir()).glob(pattern))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        rows = run_sweep(ssp_path, [{"alpha": 0.4, "stop_time": 0.1}], tmp_path, client=client,
                         progress=False)
        assert rows[0]["status"] == "ok"
        assert set(Path(tempfile.gettempdir()).glob(pattern)) == before   # while the worker lives


def test_runners_remove_what_the_tools_unpack(ssp_path):
    from snake_system.runners import RUNNERS, ToolUnavailable
    folder = Path(tempfile.gettempdir())
    before = set(folder.iterdir())
    for name in ("ecos", "ecos-cli", "fmpy-ssp", "libcosim"):
        try:
            RUNNERS[name].run(ssp_path, stop_time=0.1)
        except ToolUnavailable as exc:
            pytest.skip(str(exc))
    assert set(folder.iterdir()) - before == set()


# ----------------------------------------------------------------------------- 19 README
def test_the_docs_name_the_ecos_csv_and_the_runner_result():
    root = Path(__file__).resolve().parents[2]
    text = (root / "README.md").read_text() + (root / "docs" / "running.md").read_text()
    assert "writes system.csv (named after the archive" in text and "SnakeRobot.csv" not in text
    assert "which returns a\n`RunResult`" in text

