"""A sweep under control: a stuck variant stops at its wall-time limit as
``timeout`` while the others finish; Ctrl-C stops the sweep and its workers promptly (exit 130,
finished variants kept); workers die with a killed sweep process."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from studies.sweep import run_sweep

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc; the parent-death signal is Linux's")]


def children(pid) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry.name))
    return out


def alive(pids) -> set[int]:
    return {p for p in pids if Path(f"/proc/{p}").exists()
            and (Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z")}


def test_a_stuck_variant_times_out_and_the_others_finish(ssp_path, tmp_path):
    variants = [{"v_ref": 0.8, "stop_time": 2.0},
                {"v_ref": 0.9, "plant.max_step": 1e-6, "stop_time": 20.0},  # 10^4 RK4 sub-steps a step: ~1 min
                {"v_ref": 1.0, "stop_time": 2.0}]
    t0 = time.monotonic()
    rows = run_sweep(ssp_path, variants, tmp_path / "sweep", workers=2, progress=False,
                     time_limit=3.0)
    assert time.monotonic() - t0 < 60
    assert [r["status"] for r in rows] == ["ok", "timeout", "ok"]
    assert "wall-time limit reached at t=" in rows[1]["reason"] and "limit 3 s" in rows[1]["reason"]
    stuck = tmp_path / "sweep" / "variants" / f"{rows[1]['id']}.csv"
    assert len(stuck.read_text().splitlines()) > 10           # what it computed is kept


def start_sweep(ssp_path, out, stop=400.0):
    cmd = [sys.executable, "-m", "ssp", "sweep", str(ssp_path), "--grid", "v_ref=0.5:1.2:8",
           "--stop", str(stop), "--workers", "2", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=Path(__file__).resolve().parents[2])
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:            # until both workers run variants
        workers = children(proc.pid)
        if len(workers) >= 2 and any(Path(out, "variants").glob("*.ssv")):
            time.sleep(2.0)
            return proc, children(proc.pid)
        time.sleep(0.2)
    proc.kill()
    pytest.fail("the sweep's workers did not start")


def test_ctrl_c_stops_the_sweep_and_its_workers(ssp_path, tmp_path):
    proc, workers = start_sweep(ssp_path, tmp_path / "sweep")
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)              # what Ctrl-C in a terminal does
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: sweep interrupted (SIGINT): ") and "run it again to resume" in last
    out = tmp_path / "sweep"
    kept = len(list((out / "variants").glob("*.meta.json"))) if (out / "variants").is_dir() else 0
    assert f": {kept} of " in last                        # what the folder kept, counted there
    time.sleep(0.5)
    assert not alive(workers)
    for meta in (tmp_path / "sweep" / "variants").glob("*.meta.json"):
        assert json.loads(meta.read_text())["status"] == "ok"     # nothing half-done recorded


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_workers_exit_when_the_sweep_process_dies(ssp_path, tmp_path, sig):
    proc, workers = start_sweep(ssp_path, tmp_path / "sweep")
    assert workers
    os.kill(proc.pid, sig)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 10
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not alive(workers)
    if sig == signal.SIGTERM:
        assert proc.returncode == 143
