"""A hostile trial of the command line: over a hundred cases a new user might try, each with
the outcome the rules promise (docs/reliability.md), grouped by class.

    python scripts/hostile_trial.py [--build build] [--only CLASS]

Each case runs ``snake-cosim`` in this process (``fmpy`` ones in a subprocess) in a temporary
folder and checks: exit code, the one line ``error: ...`` or ``warning: ...`` it must print
(a text it must contain), and what it must leave behind (a symlink still a link, a FIFO still
a FIFO, the format the extension names, nothing built where nothing was asked for), and the
files, byte for byte: the archives of the build folder are as they were after every case, and
a case that is refused ("error", "fails") leaves its folder exactly as it found it (nothing
written, changed or removed). Prints a table per class and every unexpected outcome; exits 1 if
there is one.
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import io
import os
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CLASSES = {1: "output destroys what is at the path", 2: "extension ignored", 3: "FMU warnings lost",
           4: "value with no effect accepted", 5: "numerically meaningless run exits 0",
           6: "give-up guesses the cause", 7: "impossible initial state", 8: "sweep inputs checked late",
           9: "builds what was not asked for", 10: "help and cross-tool point the wrong way",
           11: "fmpy's traceback after our error", 12: "a number misread", 13: "a record refused with the wrong cause",
           14: "metadata ignored", 15: "an option given twice", 16: "a value outside its meaning accepted",
           17: "a variant counted twice", 18: "an archive checked late", 19: "a foreign record in a sweep's folder",
           20: "an input path that is no file"}


@dataclass
class Case:
    """``argv`` of snake-cosim (``fmpy ...`` in a subprocess when it starts with "fmpy"); ``expect``:
    "ok" (exit 0, no warning), "warn" (exit 0 and a warning with ``text``), "error" (exit 2 and one
    line error: with ``text``), "fails" (a non-zero exit with ``text`` anywhere in stderr);
    ``prepare(tmp)`` runs first, ``check(tmp, out, err)`` after (a reason, or None);
    ``subprocess``: run ``python -m snake_cli`` in a subprocess (where the case needs the
    process's own standard output, /dev/stdout)."""
    cls: int
    name: str
    argv: list
    expect: str
    text: str = ""
    prepare: Callable | None = None
    check: Callable | None = None
    subprocess: bool = False


def _run_cli(argv, tmp):
    from snake_cli.main import main
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    err = io.StringIO()
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(cwd)
    out.flush()
    return code, out.buffer.getvalue(), err.getvalue()


def _run_subprocess(argv, tmp):
    command = [str(Path(sys.executable).with_name("fmpy")), *map(str, argv[1:])] if argv[0] == "fmpy" \
        else [sys.executable, "-m", "snake_cli", *map(str, argv)]
    proc = subprocess.run(command, cwd=tmp, capture_output=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    return proc.returncode, proc.stdout, proc.stderr.decode("utf-8", "replace")


def judge(case: Case, code, out: bytes, err: str, tmp: Path) -> str | None:
    """None where the case ended as expected, else what happened."""
    lines = [line for line in err.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error: ")]
    said = [line for line in lines if line.startswith("warning: ")]
    if case.expect == "ok" and (code != 0 or said):
        return f"exit {code}, {lines[-1] if lines else ''}"
    if case.expect == "warn" and (code != 0 or not any(case.text in w for w in said)):
        return f"exit {code}, no warning with {case.text!r}: {said or lines[-1:]}"
    if case.expect == "error":
        extra = [line for line in lines if not line.startswith(("error: ", "warning: "))]
        if code != 2 or len(errors) != 1 or case.text not in errors[0] or extra:
            return f"exit {code}, {lines[-3:]}"
    if case.expect == "fails" and (code == 0 or case.text not in err + out.decode("utf-8", "replace")):
        return f"exit {code}, {lines[-2:]}"
    if case.check is not None:
        return case.check(tmp, out, err)
    return None


def snapshot(folder: Path, contents: bool = True) -> dict[str, tuple]:
    """{relative path: (kind, content)} of everything under ``folder``: a file's bytes (with
    ``contents``; else its size, modification time and inode: what any write changes), a
    link's target, a FIFO's or socket's kind alone (never opened)."""
    out: dict[str, tuple] = {}
    if not folder.exists():
        return out
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        st = os.lstat(path)
        mode = st.st_mode
        if stat.S_ISLNK(mode):
            out[rel] = ("link", os.readlink(path))
        elif stat.S_ISREG(mode):
            out[rel] = ("file", path.read_bytes() if contents else (st.st_size, st.st_mtime_ns, st.st_ino))
        elif stat.S_ISDIR(mode):
            out[rel] = ("dir", None)
        else:
            out[rel] = ("special", stat.S_IFMT(mode))
    return out


def changed(before: dict, after: dict) -> list[str]:
    """What differs between two snapshots: each path written, changed or removed."""
    return [f"{'removed' if p not in after else 'written' if p not in before else 'changed'} {p}"
            for p in sorted(set(before) | set(after)) if before.get(p) != after.get(p)]


def run_case(case: Case, watched: Path | None = None) -> str | None:
    """The case's outcome (None: as the rules promise); ``watched``: a folder that no case may
    change (the build's archives: each file's size, time and inode after every case; the
    trial compares its bytes before the first case and after the last)."""
    tmp = Path(tempfile.mkdtemp(prefix="hostile_"))
    try:
        if case.prepare is not None:
            case.prepare(tmp)
        kept, mine = snapshot(watched, contents=False) if watched else {}, snapshot(tmp)
        runner = _run_subprocess if case.argv[0] == "fmpy" or case.subprocess else _run_cli
        code, out, err = runner(case.argv, tmp)
        why = judge(case, code, out, err, tmp)
        if why is None and watched and (diff := changed(kept, snapshot(watched, contents=False))):
            why = f"the build folder changed: {diff[:3]}"
        if why is None and case.expect in ("error", "fails") and (diff := changed(mine, snapshot(tmp))):
            why = f"refused, yet its folder changed: {diff[:3]}"
        return why
    except Exception as exc:   # the trial itself must go on
        return f"trial error: {type(exc).__name__}: {exc}"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ---------------------------------------------------------------------------------- the cases
def cases(build: Path) -> list[Case]:
    """Every case of the trial, against the archives of ``build``."""
    S, PF, PY, F3 = build / "system.ssp", build / "path_following.ssp", build / "pythonfmu/system.ssp", \
        build / "fmi3/system.ssp"
    run = ["run", S, "--stop", "0.1"]
    out: list[Case] = []
    out += _outputs(run)
    out += _extensions(run)
    out += _warnings(S, PY)
    out += _inert(S, PF)
    out += _bounds(S, PY, build)
    out += _give_up(S, PY)
    out += _initial_states(S, PY)
    out += _sweeps(S)
    out += _builds(build)
    out += _help_and_cross_tool(S, PF, F3)
    out += _fmpy(build, S)
    out += _numbers(S) + _records(S) + _metadata(S) + _repeats(S) + _domains(S) + _limits(S) + _archives(S)
    out += _folders(S) + _input_paths(S)
    return out


def _csv_at(path):
    def check(tmp, _out, _err):
        text = (tmp / path).read_text()
        return None if text.startswith("time,") and len(text.splitlines()) == 12 else "no CSV there"
    return check


_READERS: dict = {}


def _fifo(tmp):
    os.mkfifo(tmp / "f.csv")
    got: list = []

    def read():
        with open(tmp / "f.csv", "rb") as src:
            got.append(src.read())
    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    _READERS[tmp] = (thread, got)


def _fifo_check(tmp, _out, _err):
    thread, got = _READERS.pop(tmp)
    thread.join(20)
    if not stat.S_ISFIFO(os.lstat(tmp / "f.csv").st_mode):
        return "the FIFO was replaced"
    return None if got and got[0].startswith(b"time,") else "the reader got no CSV"


def _socket(tmp):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(tmp / "s.csv"))


def _outputs(run) -> list[Case]:
    def link(tmp):
        (tmp / "data").mkdir()
        (tmp / "data/t.csv").write_text("old")
        os.symlink("data/t.csv", tmp / "link.csv")

    def link_kept(tmp, _o, _e):
        if not os.path.islink(tmp / "link.csv"):
            return "the link was replaced by a file"
        return _csv_at("data/t.csv")(tmp, _o, _e)

    def chain(tmp):
        link(tmp)
        os.symlink("link.csv", tmp / "chain.csv")

    def stdout_csv(_tmp, o, _e):
        return None if o.startswith(b"time,") else f"stdout holds {o[:40]!r}"

    def dev_null_kept(_tmp, _o, _e):
        return None if stat.S_ISCHR(os.stat("/dev/null").st_mode) else "/dev/null replaced"

    return [
        Case(1, "regular file replaced", [*run, "--out", "r.csv"], "ok",
             prepare=lambda t: (t / "r.csv").write_text("x"), check=_csv_at("r.csv")),
        Case(1, "missing file created", [*run, "--out", "new/r.csv"], "ok", check=_csv_at("new/r.csv")),
        Case(1, "symlink followed, link kept", [*run, "--out", "link.csv"], "ok", prepare=link, check=link_kept),
        Case(1, "symlink chain followed", [*run, "--out", "chain.csv"], "ok", prepare=chain,
             check=lambda t, o, e: None if os.path.islink(t / "chain.csv") else "chain replaced"),
        Case(1, "dangling symlink: its target created", [*run, "--out", "d.csv"], "ok",
             prepare=lambda t: os.symlink("target.csv", t / "d.csv"), check=_csv_at("target.csv")),
        Case(1, "symlink loop refused", [*run, "--out", "l1.csv"], "error", "symbolic link",
             prepare=lambda t: (os.symlink("l2.csv", t / "l1.csv"), os.symlink("l1.csv", t / "l2.csv"))),
        Case(1, "FIFO written as a stream", [*run, "--out", "f.csv"], "ok", prepare=_fifo, check=_fifo_check),
        Case(1, "/dev/null written, kept a device", [*run, "--out", "/dev/null"], "ok", check=dev_null_kept),
        Case(1, "/dev/stdout gets the CSV", [*run, "--out", "/dev/stdout"], "ok", check=stdout_csv,
             subprocess=True),
        Case(1, "- gets the CSV", [*run, "--out", "-"], "ok", check=stdout_csv),
        Case(1, "a folder refused", [*run, "--out", "dir"], "error", "is a directory",
             prepare=lambda t: (t / "dir").mkdir()),
        Case(1, "a socket refused", [*run, "--out", "s.csv"], "error", "is a socket", prepare=_socket),
        Case(1, "a path under a file refused", [*run, "--out", "file/r.csv"], "error", "not a writable folder",
             prepare=lambda t: (t / "file").write_text("x")),
        Case(1, "plot through a symlink", [*run, "--plot", "p.png"], "ok",
             prepare=lambda t: os.symlink("real.png", t / "p.png"),
             check=lambda t, o, e: None if os.path.islink(t / "p.png") and (t / "real.png").read_bytes()[:4]
             == b"\x89PNG" else "plot link replaced"),
        Case(1, "plot to a folder refused", [*run, "--plot", "dir"], "error", "is a directory",
             prepare=lambda t: (t / "dir").mkdir()),
        Case(1, "no side file beside a stream", [*run, "--out", "-"], "ok",
             check=lambda t, o, e: None if not list(t.iterdir()) else f"left {list(t.iterdir())}"),
    ]


def _magic(path, magic):
    def check(tmp, _o, _e):
        head = (tmp / path).read_bytes()[:len(magic)]
        return None if head == magic else f"{path} starts with {head!r}"
    return check


def _extensions(run) -> list[Case]:
    return [
        Case(2, "--out .txt refused", [*run, "--out", "r.txt"], "error", "extension '.txt'"),
        Case(2, "--out without extension refused", [*run, "--out", "result"], "error", "no extension"),
        Case(2, "--out .npz writes npz", [*run, "--out", "r.npz"], "ok", check=_magic("r.npz", b"PK")),
        Case(2, "--out .CSV writes CSV", [*run, "--out", "r.CSV"], "ok", check=_csv_at("r.CSV")),
        Case(2, "--plot .svg writes SVG", [*run, "--plot", "p.svg"], "ok", check=_magic("p.svg", b"<?xml")),
        Case(2, "--plot .pdf writes PDF", [*run, "--plot", "p.pdf"], "ok", check=_magic("p.pdf", b"%PDF")),
        Case(2, "--plot .png writes PNG", [*run, "--plot", "p.png"], "ok", check=_magic("p.png", b"\x89PNG")),
        Case(2, "--plot unknown extension refused", [*run, "--plot", "p.bmpx"], "error", "extension '.bmpx'"),
        Case(2, "--plot without extension refused", [*run, "--plot", "plot"], "error", "no extension"),
        Case(2, "refused before the run: nothing written", [*run, "--out", "r.csv", "--plot", "p.xyz"], "error",
             "extension '.xyz'", check=lambda t, o, e: None if not (t / "r.csv").exists() else "ran anyway"),
    ]


def _warnings(S, PY) -> list[Case]:
    out = []
    for archive, flavour in ((S, "native"), (PY, "pythonfmu")):
        out += [
            Case(3, f"stick-slip + RK4 warned ({flavour})", ["run", archive, "--set", "stick_slip_gait", "-v",
                 "plant.integrator=0", "--stop", "0.1"], "warn", "plant: friction_law=3 (stick-slip)"),
            Case(3, f"RK4 past the Coulomb bound warned ({flavour})", ["run", archive, "-v", "plant.friction_law=1",
                 "--stop", "0.1"], "warn", "plant: integrator=0 (rk4) with max_step=0.01 is past"),
            Case(3, f"RK4 past the viscous bound warned ({flavour})", ["run", archive, "-v", "plant.c_n=300",
                 "--stop", "0.1"], "warn", "viscous friction c_n[1]=300.0"),
        ]

    def once(tmp, _o, err):
        said = [line for line in err.splitlines() if line.startswith("warning: ")]
        return None if len(said) == len(set(said)) == 1 else f"{len(said)} warning lines"

    def recorded(tmp, _o, _e):
        text = (tmp / "sw/summary.csv").read_text()
        return None if "warnings" in text.splitlines()[0] and "stick-slip" in text else "summary lacks warnings"
    out += [
        Case(3, "a warning shown once", ["run", S, "--set", "stick_slip_gait", "-v", "plant.integrator=0",
             "--stop", "0.1"], "warn", "stick-slip", check=once),
        Case(3, "a sweep records warnings per variant", ["sweep", S, "--set", "stick_slip_gait", "--grid",
             "plant.integrator=0,1", "--stop", "0.1", "--out", "sw", "--workers", "1", "--no-progress"],
             "ok", check=recorded),
        Case(3, "the controller's curvature warning", ["run", S.parent / "path_following.ssp", "--set", "circle",
             "-v", "guidance.circle_radius=0.5", "--stop", "0.5"], "warn", "controller: curvature_in"),
    ]
    return out


def _inert(S, PF) -> list[Case]:
    why = "would have no effect"
    return [
        Case(4, "v_ref with the outer loop off", ["run", S, "--set", "straight_gait", "-v", "v_ref=0.5"], "error", why),
        Case(4, "Kp_v with the outer loop off", ["run", S, "--set", "turning_gait", "-v", "Kp_v=1"], "error", why),
        Case(4, "Coulomb mu_t on viscous ground", ["run", S, "-v", "plant.mu_t=0.3"], "error", "does not read mu_t"),
        Case(4, "viscous c_n on Coulomb ground", ["run", S, "--set", "coulomb_gait", "-v", "plant.c_n=3"], "error",
             "does not read c_n"),
        Case(4, "rtol under RK4", ["run", S, "-v", "plant.rtol=1e-6"], "error", "rk4"),
        Case(4, "a peg beyond peg_count", ["run", S, "-v", "plant.peg_x[2]=1"], "error", "peg_count = 0"),
        Case(4, "lattice radius without a lattice", ["run", S, "-v", "plant.lattice_r=0.3"], "error", "no lattice"),
        Case(4, "slope direction on flat ground", ["run", S, "-v", "plant.slope_direction=1"], "error", "slope = 0"),
        Case(4, "stick time without stiction", ["run", S, "--set", "coulomb_gait", "-v", "plant.stick_time=0.1"],
             "error", "no stiction"),
        Case(4, "snakeskin mu_f on Coulomb ground", ["run", S, "--set", "coulomb_gait", "-v", "plant.mu_f=0.2"],
             "error", "does not read mu_f"),
        Case(4, "v_ref while the guidance gives it", ["run", PF, "-v", "controller.v_ref=0.5"], "error",
             "reference_source = 1"),
        Case(4, "circle radius on a polyline", ["run", PF, "--set", "line", "-v", "guidance.circle_radius=3"],
             "error", "polyline"),
        Case(4, "ILOS gain under plain LOS", ["run", PF, "--set", "line_los", "-v", "guidance.ilos_gain=1"],
             "error", "los"),
        Case(4, "sweep over an inert value refused before any variant", ["sweep", S, "--set", "straight_gait",
             "--grid", "v_ref=0.1:0.3:3", "--out", "sw"], "error", why,
             check=lambda t, o, e: None if not (t / "sw").exists() else "the sweep folder was made"),
        Case(4, "a sweep file with an inert column refused", ["sweep", S, "--set", "straight_gait", "--file",
             "v.csv", "--out", "sw"], "error", why, prepare=lambda t: (t / "v.csv").write_text("Kp_v\n1\n2\n")),
        Case(4, "an effective value is accepted", ["run", S, "-v", "v_ref=0.5", "--stop", "0.1"], "ok"),
        Case(4, "the law's own coefficient is accepted", ["run", S, "--set", "coulomb_gait", "-v", "plant.mu_n=0.4",
             "--stop", "0.1"], "ok"),
    ]


def _bounds(S, PY, build) -> list[Case]:
    from experiments.sets import PARAMETER_SETS
    out = [
        Case(5, "--step 0.05: the joint loop", ["run", S, "--step", "0.05", "--stop", "0.5"], "warn",
             "makes the sampled joint loop unstable"),
        Case(5, "--step 0.03: the joint loop", ["run", S, "--step", "0.03", "--stop", "0.3"], "warn", "h B K_d"),
        Case(5, "--step 0.015 is within it", ["run", S, "--step", "0.015", "--stop", "0.3"], "ok"),
        Case(5, "a large Kd_phi", ["run", S, "-v", "Kd_phi=40", "--stop", "0.1"], "warn", "Kd_phi=40"),
        Case(5, "closed loop with friction_law 1 (RK4)", ["run", S, "-v", "plant.friction_law=1", "--stop", "0.1"],
             "warn", "Coulomb law's rate"),
        Case(5, "Coulomb max_step just past the bound", ["run", S, "--set", "coulomb_gait", "-v",
             "plant.integrator=0", "-v", "plant.max_step=0.006", "--stop", "0.1"], "warn", "Coulomb law's rate"),
        Case(5, "Coulomb max_step just within it", ["run", S, "--set", "coulomb_gait", "-v", "plant.integrator=0",
             "-v", "plant.max_step=0.0056", "--stop", "0.1"], "ok"),
        Case(5, "the same max_step under dopri5: no bound", ["run", S, "--set", "coulomb_gait", "-v",
             "plant.max_step=0.006", "--stop", "0.1"], "ok"),
        Case(5, "viscous c_n just past the bound", ["run", S, "-v", "plant.c_n=279", "--stop", "0.1"], "warn",
             "viscous friction"),
        Case(5, "viscous c_n just within it", ["run", S, "-v", "plant.c_n=278", "--stop", "0.1"], "ok"),
        Case(5, "a stiff peg contact under RK4", ["run", S, "--set", "peg_field", "-v", "plant.contact_k=1e8",
             "-v", "plant.integrator=0", "--stop", "0.1"], "warn", "peg contact"),
        Case(5, "the pythonfmu flavour warns alike", ["run", PY, "--set", "coulomb_gait", "-v", "plant.integrator=0",
             "-v", "plant.max_step=0.01", "--stop", "0.1"], "warn", "Coulomb law's rate"),
        Case(5, "the controller's non-finite output", ["fmpy", "simulate", build / "SnakeController.fmu",
             "--start-values", "Kp_phi", "1e308", "phi[1]", "1e10", "--stop-time", "0.1"], "fails",
             "output u[1]=-inf is not finite"),
        Case(5, "absurd gains through the master: the plant's blow-up, named", ["run", S, "-v", "Kp_phi=1e308",
             "--stop", "0.1"], "error", "numerical blow-up"),
    ]
    from experiments.paths import PATH_SETS
    out += [Case(5, f"shipped set {name} does not warn", ["run", S, "--set", name, "--stop", "0.2"], "ok")
            for name in PARAMETER_SETS]
    out += [Case(5, f"shipped set {name} of path_following.ssp does not warn",
                 ["run", build / "path_following.ssp", "--set", name, "--stop", "0.2"], "ok") for name in PATH_SETS]
    return out


def _give_up(S, PY) -> list[Case]:
    return [
        Case(6, "rtol below 100 eps refused", ["run", S, "--set", "stick_slip_gait", "-v", "plant.rtol=1e-15"],
             "error", "rtol=1e-15 is invalid: it must be >= 2.22"),
        Case(6, "rtol just below 100 eps refused", ["run", S, "--set", "stick_slip_gait", "-v", "plant.rtol=2e-14"],
             "error", "declared min"),
        Case(6, "a max_step the budget cannot reach", ["run", S, "--set", "stick_slip_gait", "-v",
             "plant.max_step=1e-6", "--step", "0.2", "--stop", "1"], "error", "more than the 100000"),
        Case(6, "the same in a sweep, before any variant", ["sweep", S, "--set", "stick_slip_gait", "--grid",
             "plant.max_step=1e-6,1e-3", "--step", "0.2", "--stop", "1", "--out", "sw"], "error",
             "more than the 100000"),
        Case(6, "a stiff ground: the budget spent, named", ["run", S, "--set", "coulomb_gait", "-v",
             "plant.integrator=1", "-v", "plant.rtol=1e-12", "-v", "plant.atol=1e-16", "-v", "plant.v_eps=1e-8",
             "--stop", "0.1"], "error", "took its 100000 steps"),
        Case(6, "the same in the pythonfmu flavour", ["run", PY, "--set", "coulomb_gait", "-v",
             "plant.integrator=1", "-v", "plant.max_step=1e-6", "--step", "0.2", "--stop", "1"], "error",
             "more than the 100000"),
    ]


def _initial_states(S, PY) -> list[Case]:
    peg = ["-v", "plant.peg_count=1", "-v", "plant.peg_r[1]=0.5"]
    return [
        Case(7, "a peg through the body", ["run", S, *peg, "--stop", "0.1"], "error", "peg 1 at (0.0, 0.0)"),
        Case(7, "the same, pythonfmu flavour", ["run", PY, *peg, "--stop", "0.1"], "error", "overlaps link"),
        Case(7, "a peg within the body radius", ["run", S, "-v", "plant.peg_count=1", "-v", "plant.peg_y[1]=0.15",
             "-v", "plant.peg_r[1]=0.1", "--stop", "0.1"], "error", "overlaps link"),
        Case(7, "a lattice over the snake", ["run", S, "--set", "peg_field", "-v", "plant.lattice_y_min=-0.1",
             "--stop", "0.1"], "error", "overlaps link"),
        Case(7, "a peg clear of the body", ["run", S, "-v", "plant.peg_count=1", "-v", "plant.peg_y[1]=3",
             "-v", "plant.peg_r[1]=0.5", "--stop", "0.1"], "ok"),
        Case(7, "a start moved onto a peg", ["run", S, "--set", "peg_field", "-v", "plant.w_y_start=1",
             "--stop", "0.1"], "error", "overlaps link"),
    ]


def _sweeps(S) -> list[Case]:
    sweep = ["sweep", S, "--out", "sw", "--no-progress", "--workers", "1"]
    return [
        Case(8, "--stop 0", [*sweep, "--grid", "v_ref=0.1,0.2", "--stop", "0"], "error", "argument --stop"),
        Case(8, "--stop -1", [*sweep, "--grid", "v_ref=0.1,0.2", "--stop", "-1"], "error", "argument --stop"),
        Case(8, "--step nan", [*sweep, "--grid", "v_ref=0.1,0.2", "--step", "nan"], "error", "argument --step"),
        Case(8, "a file's stop_time 0", [*sweep, "--file", "v.csv"], "error", "stop_time=0.0 is invalid",
             prepare=lambda t: (t / "v.csv").write_text("v_ref,stop_time\n0.1,0\n")),
        Case(8, "a CSV column twice", [*sweep, "--file", "v.csv"], "error", "'v_ref' is given twice",
             prepare=lambda t: (t / "v.csv").write_text("v_ref,v_ref\n0.1,0.2\n")),
        Case(8, "a fractional Integer in a grid", [*sweep, "--grid", "plant.peg_count=0.5,1"], "error",
             "plant.peg_count=0.5 is not an integer"),
        Case(8, "a fractional Integer in TOML", [*sweep, "--file", "v.toml"], "error", "friction_law=1.5",
             prepare=lambda t: (t / "v.toml").write_text("[[variant]]\n'plant.friction_law' = 1.5\n")),
        Case(8, "a Boolean given a number", [*sweep, "--grid", "controller.outer_loop=0.5"], "error",
             "is not a Boolean"),
        Case(8, "a declared max exceeded in a grid", [*sweep, "--grid", "plant.patch_count=1,9"], "error",
             "declared max"),
        Case(8, "--workers -1", [*sweep[:-2], "--workers", "-1", "--grid", "v_ref=0.1,0.2"], "error",
             "argument --workers"),
        Case(8, "--workers 0", [*sweep[:-2], "--workers", "0", "--grid", "v_ref=0.1,0.2"], "error",
             "argument --workers"),
        Case(8, "--max-variants 0", [*sweep, "--grid", "v_ref=0.1,0.2", "--max-variants", "0"], "error",
             "argument --max-variants"),
        Case(8, "--time-limit 0", [*sweep, "--grid", "v_ref=0.1,0.2", "--time-limit", "0"], "error",
             "argument --time-limit"),
        Case(8, "a finished variant is not a timeout", [*sweep, "--grid", "v_ref=0.1,0.2", "--stop", "0.1",
             "--time-limit", "1e-9"], "ok",
             check=lambda t, o, e: None if "timeout" not in (t / "sw/summary.csv").read_text() else "timeout"),
        Case(8, "nothing left behind by a refusal", [*sweep[:-2], "--workers", "-1", "--grid", "v_ref=0.1,0.2"],
             "error", "argument --workers", check=lambda t, o, e: None if not list(t.iterdir()) else "left files"),
    ]


def _builds(build) -> list[Case]:
    def nothing(tmp, _o, _e):
        return None if not list(tmp.rglob("*")) else f"built {sorted(p.name for p in tmp.rglob('*'))[:5]}"
    typo = "error"
    return [
        Case(9, "report --ssp typo", ["report", "--ssp", "build/sytem.ssp", "--out", "rep"], typo,
             "does not exist", check=nothing),
        Case(9, "design --ssp typo", ["design", "--ssp", "x/systen.ssp", "--out", "des"], typo, "does not exist",
             check=nothing),
        Case(9, "bench --ssp typo", ["bench", "--ssp", "b/sys.ssp", "--json", "b.json"], typo, "does not exist",
             check=nothing),
        Case(9, "sweep-example --ssp typo", ["sweep-example", "friction", "--ssp", "x/s.ssp", "--out", "sw"], typo,
             "does not exist", check=nothing),
        Case(9, "report --ssp a folder's name", ["report", "--ssp", "build", "--out", "rep"], typo, "does not exist",
             check=nothing),
    ]


def _help_and_cross_tool(S, PF, F3) -> list[Case]:
    def has(text):
        return lambda t, o, e: None if text in o.decode() else f"stdout lacks {text!r}"
    return [
        Case(10, "cross-tool on path_following.ssp without --set", ["cross-tool", PF, "--tool", "master"], "ok",
             check=has("line ")),
        Case(10, "cross-tool with a set the archive lacks", ["cross-tool", PF, "--set", "closed_loop", "--tool",
             "master"], "error", "known: line"),
        Case(10, "--list-sets, as run --help says", ["cross-tool", PF, "--list-sets"], "ok", check=has("zigzag")),
        Case(10, "run --help names a command that lists sets", ["run", "--help"], "ok", check=has("--list-sets")),
        Case(10, "sweep --help says a file's stop_time wins", ["sweep", "--help"], "ok", check=has("stop_time")),
        Case(10, "the C host on FMI 3.0 names the version", ["cross-tool", F3, "--set", "straight_gait", "--tool",
             "c-host"], "error", "no tool could run", check=has("FMI 3.0")),
        Case(10, "differences are to the master", ["cross-tool", S, "--set", "straight_gait", "--tool",
             "master-jacobi"], "ok", check=lambda t, o, e: None if "%" in o.decode() and "100.000 %" not in
             o.decode() else "no difference column"),
    ]


def _fmpy(build, S) -> list[Case]:
    plant = build / "SnakePlant.fmu"
    out = []
    for name, value, said in (("friction_law", "7", "friction_law=7"), ("m[1]", "-1", "m[1]=-1.0"),
                              ("integrator", "2", "integrator=2")):
        out.append(Case(11, f"fmpy simulate {name}={value}: our error, then fmpy's traceback",
                        ["fmpy", "simulate", plant, "--start-values", name, value], "fails", said))
        out.append(Case(11, f"snake-cosim run -v plant.{name}={value}: one line",
                        ["run", S, "-v", f"plant.{name}={value}"], "error", said))
    return out


def _ssd_copy(S, edit):
    """prepare(tmp): a copy of the archive S as tmp/a.ssp, its SystemStructure.ssd changed by
    ``edit(root)`` (lxml)."""
    import zipfile

    from lxml import etree

    def prepare(tmp):
        with zipfile.ZipFile(S) as z:
            entries = {i.filename: z.read(i.filename) for i in z.infolist()}
        root = etree.fromstring(entries["SystemStructure.ssd"])
        edit(root)
        entries["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
        with zipfile.ZipFile(tmp / "a.ssp", "w") as z:
            for name, data in entries.items():
                z.writestr(name, data)
    return prepare


def _record(rows="time,plant.w_x\n0.0,0.0\n0.5,0.1\n1.0,0.2\n", meta=None):
    """prepare(tmp): a fit record tmp/r.csv (and its r.meta.json where ``meta`` is text)."""
    def prepare(tmp):
        (tmp / "r.csv").write_text(rows, encoding="utf-8")
        if meta is not None:
            (tmp / "r.meta.json").write_text(meta, encoding="utf-8")
    return prepare


def _numbers(S) -> list[Case]:
    sweep = ["sweep", S, "--out", "sw", "--no-progress", "--workers", "1"]
    fit = ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1", "--out", "fit"]
    return [
        Case(12, "--stop 0_5", ["run", S, "--stop", "0_5"], "error", "argument --stop: '0_5' is invalid"),
        Case(12, "-v with an underscore", ["run", S, "--stop", "0.1", "-v", "plant.m[1]=1_0"], "error",
             "plant.m[1]='1_0' is not a real number"),
        Case(12, "a grid of infinity", [*sweep, "--grid", "v_ref=infinity,0.2"], "error", "values must be numbers"),
        Case(12, "a CSV cell in Arabic-Indic digits", [*sweep, "--file", "v.csv"], "error",
             "line 2, column 1 (v_ref): '٣' is not a number", prepare=lambda t: (t / "v.csv").write_text(
                 "v_ref\n٣\n", encoding="utf-8")),
        Case(12, "--workers 1_0", [*sweep[:-2], "--workers", "1_0", "--grid", "v_ref=0.1"], "error",
             "argument --workers: '1_0' is invalid"),
        Case(12, "--n-links 0x6", ["build", "--n-links", "0x6", "--out-dir", "b"], "error", "argument --n-links"),
        Case(12, "--start -1e-3 is a value", ["run", S, "--start", "-1e-3", "--stop", "0.05"], "ok"),
        Case(12, "--sigma with an underscore", [*fit, "--sigma", "plant.w_x=1_0"], "error",
             "--sigma 'plant.w_x=1_0': '1_0' is not a number", prepare=_record()),
    ]


def _records(S) -> list[Case]:
    fit = ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1", "--out", "fit"]
    return [
        Case(13, "a NaN in the time column", fit, "error",
             "r.csv, line 3, column 1 (time): 'nan' is not a finite number",
             prepare=_record("time,plant.w_x\n0.0,0.0\nnan,0.1\n1.0,0.2\n")),
        Case(13, "a header column twice", fit, "error", "column 'plant.w_x' is given twice",
             prepare=_record("time,plant.w_x,plant.w_x\n0.0,0.0,0.0\n1.0,0.2,0.2\n")),
        Case(13, "an empty cell", fit, "error", "r.csv, line 3, column 2 (plant.w_x): the cell is empty",
             prepare=_record("time,plant.w_x\n0.0,0.0\n0.5,\n1.0,0.2\n")),
        Case(13, "no rows after the header", fit, "error", "no rows after the header",
             prepare=_record("time,plant.w_x\n")),
        Case(13, "time that falls, at the file's line", fit, "error",
             "r.csv, line 5, column 1 (time): time must increase from row to row",
             prepare=_record("time,plant.w_x\n0.0,0.0\n\n0.5,0.1\n0.4,0.2\n")),
        Case(13, "a row short of cells", fit, "error", "r.csv, line 3: 1 values for 2 columns",
             prepare=_record("time,plant.w_x\n0.0,0.0\n0.5\n")),
    ]


def _metadata(S) -> list[Case]:
    fit = ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1", "--out", "fit"]
    return [
        Case(14, "time in ms", fit, "error", "column 'time' is in 'ms', the archive's in 's'",
             prepare=_record(meta='{"units": {"time": "ms"}}')),
        Case(14, "positions in mm", fit, "error", "column 'plant.w_x' is in 'mm', the archive's in 'm'",
             prepare=_record(meta='{"units": {"plant.w_x": "mm"}}')),
        Case(14, "malformed .meta.json", fit, "error", "r.meta.json: is not valid JSON",
             prepare=_record(meta='{"units": ')),
        Case(14, ".meta.json of a list", fit, "error", "r.meta.json: expected a JSON object",
             prepare=_record(meta="[1, 2]")),
        Case(14, "units that are no mapping", fit, "error", "r.meta.json: expected a JSON object",
             prepare=_record(meta='{"units": ["m"]}')),
    ]


def _repeats(S) -> list[Case]:
    fit = ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1", "--out", "fit"]
    sweep = ["sweep", S, "--out", "sw", "--no-progress", "--workers", "1"]
    return [
        Case(15, "--sigma twice", [*fit, "--sigma", "plant.w_x=0.01", "--sigma", "plant.w_x=0.02"], "error",
             "plant.w_x is given twice ('plant.w_x=0.01' and 'plant.w_x=0.02')", prepare=_record()),
        Case(15, "-v twice", ["run", S, "-v", "v_ref=0.5", "-v", "v_ref=0.7"], "error", "v_ref is given twice"),
        Case(15, "--grid twice", [*sweep, "--grid", "v_ref=0.1", "--grid", "v_ref=0.2"], "error",
             "v_ref is given twice"),
        Case(15, "--column twice", [*fit, "--column", "plant.w_x", "--column", "plant.w_x"], "error",
             "plant.w_x is given twice", prepare=_record()),
        Case(15, "--param twice", [*fit, "--param", "plant.c_t=0.02:2"], "error", "plant.c_t is given twice",
             prepare=_record()),
        Case(15, "--param overlapping a link of it", [*fit, "--param", "plant.c_t[2]=0.02:2"], "error",
             "--param plant.c_t[2] and --param plant.c_t both set plant.c_t[2]", prepare=_record()),
        Case(15, "a --sigma for a column not fitted", [*fit, "--sigma", "plant.w_y=0.01"], "error",
             "--sigma plant.w_y: the column is not fitted", prepare=_record()),
    ]


def _domains(S) -> list[Case]:
    fit = ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1", "--out", "fit"]
    return [
        Case(16, f"--sigma {text}", [*fit, "--sigma", f"plant.w_x={text}"], "error", said, prepare=_record())
        for text, said in (("-1", "a noise must be a finite number > 0"), ("0", "a noise must be a finite number > 0"),
                           ("nan", "is not a finite number"), ("inf", "is not a finite number"))
    ] + [
        Case(16, "a start of inf", ["fit", S, "--record", "r.csv", "--param", "plant.c_t=0.01:1:inf", "--out", "fit"],
             "error", "the start 'inf' must be a finite number", prepare=_record()),
        Case(16, "a mass of 0 (below its declared min)", ["run", S, "--stop", "0.1", "-v", "plant.m[1]=0"], "error",
             "plant.m[1]=0.0 is invalid: it must be > 0.0 (its declared min is 5e-324"),
    ]


def _limits(S) -> list[Case]:
    sweep = ["sweep", S, "--out", "sw", "--no-progress", "--workers", "1"]
    return [
        Case(17, "a grid value twice", [*sweep, "--grid", "v_ref=0.1,0.1"], "error", "0.1 is given twice"),
        Case(17, "a grid whose points round together", [*sweep, "--grid", "v_ref=0.1:0.1000000000001:3"], "error",
             "is given twice"),
        Case(17, "a CSV variant twice", [*sweep, "--file", "v.csv"], "error", "line 3: the variant of line 2 again",
             prepare=lambda t: (t / "v.csv").write_text("v_ref\n0.1\n0.1\n")),
        Case(17, "a TOML variant twice", [*sweep, "--file", "v.toml"], "error", "variant 2: the variant of variant 1",
             prepare=lambda t: (t / "v.toml").write_text("[[variant]]\nv_ref = 0.1\n[[variant]]\nv_ref = 0.1\n")),
        Case(17, "a CSV variant twice, spelled otherwise", [*sweep, "--file", "v.csv"], "error",
             "the variant of line 2 again", prepare=lambda t: (t / "v.csv").write_text("v_ref\n0.1\n1e-1\n")),
    ]


def _archives(S) -> list[Case]:
    from ssp.namespaces import NS

    def connections(root):
        return root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)

    def feed_twice(k):
        def edit(root):
            extra = copy.deepcopy(connections(root)[k])
            source = connections(root)[(k + 1) % len(connections(root))]
            extra.set("startElement", source.get("startElement"))
            extra.set("startConnector", source.get("startConnector"))
            connections(root)[k].getparent().append(extra)
        return edit

    def repeat(root):
        first = connections(root)[0]
        first.getparent().append(copy.deepcopy(first))

    def connector(change):
        def edit(root):
            typed = root.find("ssd:System/ssd:Elements/ssd:Component/ssd:Connectors/ssd:Connector/ssc:Real", NS)
            change(typed)
        return edit

    def to_integer(typed):
        typed.tag = f"{{{NS['ssc']}}}Integer"
        typed.attrib.pop("unit", None)
    run = ["run", "a.ssp", "--stop", "0.05"]
    return [
        Case(18, "an input fed twice (the first)", run, "error", "is fed by two connections",
             prepare=_ssd_copy(S, feed_twice(0))),
        Case(18, "an input fed twice (the last)", run, "error", "is fed by two connections",
             prepare=_ssd_copy(S, feed_twice(-1))),
        Case(18, "a connection twice", run, "error", "is given twice", prepare=_ssd_copy(S, repeat)),
        Case(18, "a connector in mm", run, "error", "is declared in 'mm', its FMU variable in 'N.m'",
             prepare=_ssd_copy(S, connector(lambda t: t.set("unit", "mm")))),
        Case(18, "a connector declared Integer", run, "error", "is declared Integer, its FMU variable is Real",
             prepare=_ssd_copy(S, connector(to_integer))),
        Case(18, "a sweep of an input fed twice", ["sweep", "a.ssp", "--grid", "v_ref=0.1", "--out", "sw",
             "--no-progress"], "error", "is fed by two connections", prepare=_ssd_copy(S, feed_twice(2))),
    ]


def _folders(S) -> list[Case]:
    def foreign(text):
        def prepare(tmp):
            (tmp / "sw" / "variants").mkdir(parents=True)
            (tmp / "sw" / "variants" / "x.meta.json").write_text(text)
        return prepare
    sweep = ["sweep", S, "--grid", "v_ref=0.5", "--stop", "0.05", "--out", "sw", "--no-progress", "--workers", "1"]
    return [Case(19, f"variants/x.meta.json: {name}", sweep, "error", f"x.meta.json: is not a variant record ({said}",
                 prepare=foreign(text))
            for name, text, said in (("not JSON", "{", "Expecting"), ("a list", "[1]", "a JSON list"),
                                     ("no values", '{"status": "ok"}', "no 'values' object"),
                                     ("no status", '{"values": {}}', "no 'status' text"),
                                     ("a text value", '{"values": {"v": "x"}, "status": "ok"}', "its value 'v'"))]


def _input_paths(S) -> list[Case]:
    fit = ["fit", S, "--param", "plant.c_t=0.01:1", "--out", "fit", "--record"]
    return [
        Case(20, "run a folder", ["run", "d", "--stop", "0.05"], "error", "SSP file 'd' is a folder, not a file",
             prepare=lambda t: (t / "d").mkdir()),
        Case(20, "run a FIFO", ["run", "f", "--stop", "0.05"], "error", "SSP file 'f' is a FIFO, not a file",
             prepare=lambda t: os.mkfifo(t / "f")),
        Case(20, "run a device", ["run", "/dev/null", "--stop", "0.05"], "error", "is a character device"),
        Case(20, "a record that is a FIFO", [*fit, "f"], "error", "record 'f' is a FIFO, not a file",
             prepare=lambda t: os.mkfifo(t / "f")),
        Case(20, "a variants file that is a dangling link", ["sweep", S, "--file", "v.csv", "--out", "sw"], "error",
             "variants file 'v.csv' is a symbolic link to 'nowhere.csv', which does not exist",
             prepare=lambda t: os.symlink("nowhere.csv", t / "v.csv")),
        Case(20, "a record's metadata that is a folder", [*fit, "r.csv"], "error",
             "the record's metadata 'r.meta.json' is a folder",
             prepare=lambda t: (_record()(t), (t / "r.meta.json").mkdir())),
    ]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--only", type=int, default=None, help="run the cases of one class")
    a = p.parse_args(argv)
    all_cases = [c for c in cases(Path(a.build).resolve()) if a.only in (None, c.cls)]
    results = Counter()
    failures = []
    t0 = time.perf_counter()
    build = Path(a.build).resolve()
    before = snapshot(build)
    for c in all_cases:
        why = run_case(c, build)
        results[c.cls, why is None] += 1
        if why is not None:
            failures.append(f"class {c.cls}, {c.name}: {why}")
    print(f"{'class':>5}  {'cases':>5}  {'as expected':>11}  what")
    for k, text in CLASSES.items():
        n = results[k, True] + results[k, False]
        if n:
            print(f"{k:>5}  {n:>5}  {results[k, True]:>11}  {text}")
    total = len(all_cases)
    print(f"{'all':>5}  {total:>5}  {total - len(failures):>11}  ({time.perf_counter() - t0:.0f} s)")
    failures += [f"the build folder's bytes changed over the trial: {d}" for d in changed(before, snapshot(build))]
    for f in failures:
        print("UNEXPECTED", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
