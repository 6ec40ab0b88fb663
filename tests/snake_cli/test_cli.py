"""``python -m ssp``: CSV export, and one readable error line with exit code 2 on bad input."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cosim.master import simulate
from cosim.results import read_csv


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "ssp", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_run_writes_csv_with_units_and_matches_the_api(ssp_path, tmp_path):
    out = tmp_path / "results.csv"
    proc = run_cli("run", ssp_path, "--set", "straight_gait", "--stop", 2, "--out", out)
    assert proc.returncode == 0, proc.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "plant.w_x" in header and "controller.u[3]" in header
    assert "plant.x[6]" in header and "plant.y[1]" in header and "controller.omega" in header
    meta = json.loads((tmp_path / "results.meta.json").read_text())
    assert meta["units"]["plant.v"] == "m/s" and meta["units"]["plant.u[1]"] == "N.m"
    assert meta["parameter_set"] == "straight_gait" and meta["step_size"] == 0.01
    from_csv = read_csv(out)
    direct = simulate(ssp_path, "straight_gait", stop_time=2.0)
    for name in direct.dtype.names:
        np.testing.assert_array_equal(from_csv[name], direct[name])   # %.17g round-trips
    assert not list(tmp_path.glob("*.part"))


@pytest.mark.parametrize("args,message", [
    (["--set", "nope"], "parameter set 'nope' is not in"),
    (["-v", "controller.nope=1"], "controller.nope: SnakeController has no variable 'nope'"),
    (["-v", "plant.m[1]=0"],
     "error: plant.m[1]=0.0 is invalid: it must be > 0.0 (its declared min is 5e-324"),
    (["-v", "controller.T_f=-1"], "error: controller.T_f=-1.0 is invalid: it must be >= 0.0 (its declared min)"),
    (["-v", "plant.c_t[2]=-1"], "c_t[2]=-1.0 is invalid: it must be >= 0.0"),
    (["-v", "controller.outer_loop=maybe"], "outer_loop='maybe' is not a Boolean"),
    (["-v", "controller.v_ref=fast"], "v_ref='fast' is not a real number"),
    (["-v", "controller.v_ref=nan"], "v_ref=nan is invalid: it must be finite"),
    (["-v", "plant.v=1"], "plant.v is an output and cannot be set"),
    (["--step", "0"], "argument --step: 0 is invalid: it must be > 0"),
    (["--step", "-0.01"], "argument --step: -0.01 is invalid: it must be > 0"),
    (["--step", "nan"], "argument --step: nan is invalid: it must be a finite number"),
    (["--step", "100"], "step_size=100.0 is invalid: it must be <= stop_time - start_time"),
    (["--stop", "-1"], "stop_time=-1.0 is invalid: it must be > start_time=0.0"),
])
def test_bad_input_gives_one_line_and_exit_2(ssp_path, tmp_path, args, message):
    out = tmp_path / "r.csv"
    proc = run_cli("run", ssp_path, *args, "--out", out)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], proc.stderr
    assert not out.exists()


def test_missing_and_corrupt_archives(tmp_path):
    proc = run_cli("run", tmp_path / "absent.ssp")
    assert proc.returncode == 2 and "does not exist" in proc.stderr
    bad = tmp_path / "bad.ssp"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    proc = run_cli("run", bad)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not an SSP archive" in proc.stderr


def test_build_refuses_bad_link_count(tmp_path):
    proc = run_cli("build", "--n-links", "70", "--out-dir", tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("error: n_links=70 is invalid: the number of links must be "
                                   "an integer in [2, 64]")


def test_written_files_get_the_usual_permissions(ssp_path, tmp_path):
    """Atomic writes go through a private temporary file; the result still gets 0666 & ~umask."""
    import os
    out = tmp_path / "r.csv"
    assert run_cli("run", ssp_path, "--stop", "0.1", "--out", out).returncode == 0
    mask = os.umask(0)
    os.umask(mask)
    for path in (out, tmp_path / "r.meta.json"):
        assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_every_command_and_every_option_has_help_text():
    """One CLI: every study is a subcommand, and nothing in it is undocumented."""
    import argparse

    from snake_cli.main import COMMANDS, build_parser
    parser = build_parser(COMMANDS)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == {"build", "run", "paper", "sweep", "sweep-example", "report",
                                "design", "bench", "cross-tool", "fit", "evidence", "study-obstacles",
                                "view", "info"} == set(COMMANDS)
    undocumented = [f"{name} {action.dest}" for name, command in sub.choices.items()
                    for action in command._actions
                    if not isinstance(action, argparse._HelpAction) and not action.help]
    assert undocumented == []


def test_start_values_take_bare_and_per_link_names(ssp_path, tmp_path):
    """-v v_ref=0.5 (one component has it) and -v plant.c_n=5 (every link), as sweeps do."""
    import json
    out = tmp_path / "r.csv"
    proc = subprocess.run([sys.executable, "-m", "ssp", "run", str(ssp_path), "--stop", "0.1",
                           "-v", "v_ref=0.5", "-v", "plant.c_n=5", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    applied = json.loads(out.with_suffix(".meta.json").read_text())["start_values"]
    assert applied == {"controller.v_ref": "0.5", **{f"plant.c_n[{i}]": "5" for i in range(1, 7)}}


def test_the_drawn_body_has_the_runs_link_lengths(ssp_path):
    """The result carries the link half lengths of its parameters (set and start values), and
    the body drawn from them has joints 2 l_i apart, the constraint the plant keeps."""
    from cosim.master import simulate
    from snake_system.plots import body
    r = simulate(ssp_path, "closed_loop", stop_time=3.0, start_values={"plant.l[2]": 0.5, "plant.l[5]": 1.5})
    assert r.link_half_lengths.tolist() == [1.0, 0.5, 1.0, 1.0, 1.5, 1.0]
    for k in (0, len(r) // 2, len(r) - 1):
        ex, ey = body(r, k)
        np.testing.assert_allclose(np.hypot(np.diff(ex), np.diff(ey)), 2 * r.link_half_lengths, rtol=1e-9)


@pytest.mark.parametrize("argv,absent", [
    (["--help"], ("numpy", "fmpy", "control", "scipy", "matplotlib")),
    (["run", "--help"], ("control", "scipy", "matplotlib", "dask")),
])
def test_a_command_imports_only_what_it_needs(argv, absent):
    """The parser of a command is built from its own module only: --help imports nothing
    heavy, `run` no python-control, scipy, matplotlib or dask (a CLI that starts at
    once; its times are in `make bench`)."""
    code = ("import sys\nfrom snake_cli.main import main\ntry:\n    main(sys.argv[1:])\n"
            "except SystemExit:\n    pass\nprint('\\n' + ' '.join(sorted(m for m in sys.modules if '.' not in m)))")
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=60)
    loaded = set(proc.stdout.splitlines()[-1].split())
    assert proc.returncode == 0 and "snake_cli" in loaded, proc.stderr
    assert loaded.isdisjoint(absent), sorted(loaded & set(absent))


@pytest.mark.parametrize("raised,code,said", [("KeyboardInterrupt", 130, "SIGINT"), ("Terminated", 143, "SIGTERM")])
def test_a_signal_outside_the_stepping_ends_the_command_with_one_line(monkeypatch, capsys, raised, code, said):
    """SIGINT or SIGTERM while, e.g., the CSV is written (the master's stepping handles its own):
    exit 130 / 143 and one line, no traceback."""
    from snake_cli import main as cli_main
    from studies import run as run_command

    def interrupted(args):
        raise KeyboardInterrupt if raised == "KeyboardInterrupt" else cli_main.Terminated
    monkeypatch.setattr(run_command, "_execute", interrupted)
    assert cli_main.main(["run", "build/system.ssp"]) == code
    assert capsys.readouterr().err == f"error: interrupted ({said})\n"
