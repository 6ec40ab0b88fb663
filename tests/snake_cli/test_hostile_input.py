"""Hostile input: each case ends in one clear line and exit code 2 (130/143 for
Ctrl-C/SIGTERM), early, naming the user's variable, file or path; nothing computed is lost."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile

import pytest

from cosim.master import simulate
from cosim.results import read_csv
from tests.helpers import FLAVOURS, flavour_build

pytestmark = pytest.mark.slow


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ssp", *map(str, args)], capture_output=True,
                          text=True, timeout=120, **kw)


def one_error_line(proc, code=2):
    assert proc.returncode == code, proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("error: ")]
    assert lines and "Traceback" not in proc.stderr
    return lines[0]


@pytest.mark.parametrize("args,message", [
    (["-v", "plant.max_step=1e-9"], "plant.max_step=1e-09 is invalid: it must be >= 1e-06 (its declared min)"),
    (["-v", "plant.patch_count=9"], "plant.patch_count=9.0 is invalid: it must be <= 4 (its declared max)"),
    (["--step", "1e-300"], "step_size=1e-300 is invalid: 20.0 s would take 2e+301 steps, at most 1e+08"),
    (["--stop", "1e6"], "the result would take"),
    (["-v", "plant.u[1]=100"], "plant.u[1] is an input connected to controller.u[1], which sets it at every step"),
])
def test_bad_run_arguments_fail_at_once_naming_them(ssp_path, args, message):
    t0 = time.perf_counter()
    line = one_error_line(cli("run", ssp_path, *args))
    assert message in line
    assert time.perf_counter() - t0 < 30.0                  # refused before running


def test_a_long_run_is_refused_from_python_too(ssp_path):
    with pytest.raises(ValueError, match=r"the result would take [0-9.]+ GiB .* at most 4 GiB"):
        simulate(ssp_path, "closed_loop", stop_time=1e6)


def test_output_paths_are_checked_before_the_run(ssp_path, tmp_path):
    assert "is a directory, not a file" in one_error_line(cli("run", ssp_path, "--out", tmp_path))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    line = one_error_line(cli("run", ssp_path, "--out", blocker / "r.csv"))
    assert f"--out {str(blocker / 'r.csv')!r} cannot be written" in line


def test_sweep_axes_given_twice_or_under_two_names_are_refused(ssp_path, tmp_path):
    twice = cli("sweep", ssp_path, "--grid", "alpha=0.3,0.5", "--grid", "alpha=0.6", "--out", tmp_path / "a")
    assert "argument --grid: alpha is given twice ('alpha=0.3,0.5' and 'alpha=0.6')" in one_error_line(twice)
    aliases = cli("sweep", ssp_path, "--grid", "alpha=0.3", "--grid", "controller.alpha=0.6",
                  "--out", tmp_path / "b")
    assert "sets controller.alpha again" in one_error_line(aliases)


def test_sweep_files_name_file_line_and_column(ssp_path, tmp_path):
    long_row = tmp_path / "long.csv"
    long_row.write_text("alpha,beta\n0.5,1.0\n0.6,1.1,7\n")
    assert f"{long_row}, line 3: 3 values for 2 columns" in one_error_line(
        cli("sweep", ssp_path, "--file", long_row, "--out", tmp_path / "a"))
    text = tmp_path / "text.csv"
    text.write_text("alpha,beta\n0.5,fast\n")
    assert f"{text}, line 2, column 2 (beta): 'fast' is not a number" in one_error_line(
        cli("sweep", ssp_path, "--file", text, "--out", tmp_path / "b"))


def test_a_missing_ssv_and_a_malformed_ssd_are_named(ssp_path, tmp_path):
    with zipfile.ZipFile(ssp_path) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    missing = tmp_path / "missing.ssp"
    with zipfile.ZipFile(missing, "w") as z:
        for name, data in entries.items():
            if name != "resources/closed_loop_plant.ssv":
                z.writestr(name, data)
    assert "SystemStructure.ssd binds 'resources/closed_loop_plant.ssv', which is missing" in one_error_line(
        cli("run", missing, "--stop", "0.1"))
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(broken, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data[:200] if name == "SystemStructure.ssd" else data)
    line = one_error_line(cli("run", broken, "--stop", "0.1"))
    assert "SystemStructure.ssd is not well-formed XML: " in line and len(line) > 80


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_and_sigterm_stop_a_run_cleanly_keeping_the_rows(ssp_path, tmp_path, sig, code):
    """The signal only sets a flag the master checks between steps: the run ends with
    'interrupted (...) at t=...', the rows so far in <out>.partial.csv, its temporary folder of
    unpacked FMUs removed, and exit code 130 (SIGINT) or 143 (SIGTERM)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "r.csv"
    # peg_field (0.5 ms plant sub-steps among 120 pegs): 2000 s take well over 2 s to step
    proc = subprocess.Popen([sys.executable, "-m", "ssp", "run", str(ssp_path), "--set", "peg_field",
                             "--stop", "2000", "--out", str(out)], stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(tmp)})
    deadline = time.time() + 60
    while time.time() < deadline and not any(tmp.glob("cosim_master_*")):
        time.sleep(0.1)
    time.sleep(2.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    assert f"interrupted ({sig.name}) at t=" in err
    partial = read_csv(out.with_suffix(".partial.csv"))
    assert len(partial) > 10 and partial["time"][0] == 0.0
    assert not out.exists()
    assert list(tmp.iterdir()) == []


def test_a_non_ascii_temporary_folder_does_not_crash_the_master(ssp_path, tmp_path):
    """The master unpacks under an ASCII folder anyway (pythonfmu's own wrapper crashes under a
    non-ASCII path; ours decodes the path, test below)."""
    tmp = tmp_path / "tmpü"
    tmp.mkdir()
    proc = cli("run", ssp_path, "--stop", "0.1", env={**os.environ, "TMPDIR": str(tmp)})
    assert proc.returncode == 0, proc.stderr
    assert "11 rows" in proc.stdout


# ---------------------------------------------------------------- host crashes
# Each case runs in a subprocess, as a crash would take the test session with it. They need the
# project's wrapper (fmu_framework.wrapper); with pythonfmu's own binary they crash the host.
def fmpy_cli(*args, **kw):
    return subprocess.run([os.path.join(os.path.dirname(sys.executable), "fmpy"), *map(str, args)],
                          capture_output=True, text=True, timeout=120, **kw)


@pytest.fixture(scope="module")
def patched(built):
    """The pythonfmu flavour, with the project's wrapper."""
    python = flavour_build(built, "pythonfmu")
    with zipfile.ZipFile(python["plant"]) as z:
        if '"binary": "patched"' not in z.read("resources/fmu_build.json").decode():
            pytest.skip("the FMUs carry pythonfmu's own wrapper (no C++ compiler at build time)")
    return python


@pytest.fixture(params=FLAVOURS)
def hosted(request, built, patched):
    """Each flavour: the native FMUs and the pythonfmu ones with the project's wrapper."""
    if request.param == "pythonfmu":
        return patched
    if built["flavour"] != "native":
        pytest.skip("no native build here (no C compiler)")
    return built


def test_an_fmu_unpacked_under_a_non_ascii_path_runs(hosted, tmp_path):
    patched = hosted
    tmp = tmp_path / "tmpü"
    tmp.mkdir()
    proc = fmpy_cli("simulate", patched["plant"], "--stop-time", "0.1", "--output-file",
                    tmp_path / "o.csv", env={**os.environ, "TMPDIR": str(tmp)})
    assert proc.returncode == 0, proc.stderr[-500:]
    assert len((tmp_path / "o.csv").read_text().splitlines()) > 10


@pytest.mark.parametrize("debug", [True, False])
@pytest.mark.parametrize("start,message", [
    (["m[1]", "-1"], "[plant] m[1]=-1.0 is invalid: it must be > 0.0"),
    (["Kp_phi", "1e6"], "[plant] numerical blow-up"),
])
def test_the_container_shows_the_inner_fmus_message_and_never_crashes(hosted, tmp_path, debug,
                                                                    start, message):
    """``fmpy simulate system.ssp`` runs fmpy's container FMU; with --debug-logging it crashed
    (pythonfmu's wrapper called the logger through a pointer the container does not keep), and
    without it the reason was dropped. Now: fmpy's own error exit (1), the FMU's message shown."""
    flags = ["--debug-logging"] if debug else []
    proc = fmpy_cli("simulate", hosted["ssp"], *flags, "--start-values", *start,
                    "--output-file", tmp_path / "o.csv")
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-500:])
    assert message in proc.stdout + proc.stderr


def test_a_good_container_run_with_debug_logging_completes(hosted, tmp_path):
    proc = fmpy_cli("simulate", hosted["ssp"], "--debug-logging", "--stop-time", "0.5",
                    "--output-file", tmp_path / "o.csv")
    assert proc.returncode == 0, proc.stderr[-500:]
    assert "plant step: compiled C kernel" in proc.stdout or "plant step: numpy model" in proc.stdout


def test_an_fmu_without_its_slave_script_fails_to_instantiate_with_a_message(patched, tmp_path):
    broken = tmp_path / "SnakePlant.fmu"
    with zipfile.ZipFile(patched["plant"]) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            if item.filename != "resources/SnakePlant.py":
                zout.writestr(item, zin.read(item.filename))
    proc = fmpy_cli("simulate", broken)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-500:])
    assert "SnakePlant.py is missing from the FMU's resources" in proc.stdout + proc.stderr
    code = ("import sys, tempfile; from cosim.instance import FmuInstance\n"
            "try:\n    FmuInstance('plant', sys.argv[1], tempfile.mkdtemp())\n"
            "except RuntimeError as exc:\n    print(exc)")
    out = subprocess.run([sys.executable, "-c", code, str(broken)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and "fmi2Instantiate failed:" in out.stdout
    assert "SnakePlant.py is missing" in out.stdout


def test_a_server_that_accepts_and_says_nothing_is_no_dask_scheduler_within_the_timeout():
    """A plain TCP server on 127.0.0.1 that accepts and says nothing (dask's own Client would
    wait for ever on it): the probe names the address once its timeout has passed (0.5 s here;
    the sweep's is SCHEDULER_TIMEOUT, 10 s), not before and not much after."""
    import socket
    import threading

    from studies.sweep.backends import SCHEDULER_TIMEOUT, probe_scheduler
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]
    stop = threading.Event()

    def accept():
        server.settimeout(0.1)
        held = []
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                continue
        for c in held:
            c.close()
    threading.Thread(target=accept, daemon=True).start()
    try:
        t0 = time.perf_counter()
        with pytest.raises(ValueError) as caught:
            probe_scheduler(f"tcp://127.0.0.1:{port}", timeout=0.5)
        elapsed = time.perf_counter() - t0
    finally:
        stop.set()
        server.close()
    assert f"scheduler 'tcp://127.0.0.1:{port}': no Dask scheduler answered within 0.5 s" in str(caught.value)
    assert 0.5 <= elapsed < 5.0 and SCHEDULER_TIMEOUT == 10.0


def test_a_sweep_on_an_address_where_nothing_listens_is_one_line_naming_it(ssp_path, tmp_path):
    """The sweep's probe on a closed port of 127.0.0.1: one line naming the address, exit 2."""
    import socket
    with socket.socket() as sock:                    # a port that was free a moment ago
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    proc = cli("sweep", ssp_path, "--grid", "alpha=0.4", "--scheduler", f"tcp://127.0.0.1:{port}",
               "--out", tmp_path / "s", "--no-progress")
    line = one_error_line(proc)
    assert f"scheduler 'tcp://127.0.0.1:{port}': no Dask scheduler answered within 10 s" in line
    assert not (tmp_path / "s").exists()
