"""A sweep killed at any point of its writes, or on a full disk, resumes to the fault-free
sweep's folder (docs/sweeps.md, Durability).

The harness runs ``snake-cosim sweep`` as its own process group with a fault injected at the
K-th point of the write path (fmu_framework/faults.py: every file passes three points, its
temporary file made, its content written, renamed), then runs the same command again, without
the fault, and compares the folder with a fault-free sweep's: the same files, each result's
arrays equal, the .ssv files equal byte for byte, the records and the summary's rows equal with
their wall times aside, and no temporary file left.
"""
from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

#: three variants of 0.5 s, one worker (the points of its writes come in one order)
GRID = ["--set", "straight_gait", "--grid", "alpha=0.3,0.4,0.5", "--stop", "0.5", "--workers", "1",
        "--format", "npz", "--no-progress"]
#: the points of that sweep's writes: the folder's runs.json's 3, 3 variants x 3 files x 3
#: points, then the summary's 3
POINTS = 33
#: the kill points make test takes: every point of runs.json, of the first two variants' files
#: (each stage of each kind of file) and of the summary
KILL_AT = [*range(1, 22), 31, 32, 33]
TIME_FIELDS = {"wall_s"}


def sweep(ssp, out: Path, fault: str | None = None, counter: Path | None = None, kill_after: float | None = None):
    """The sweep command as its own process group; ``fault`` (faults.py's spec, counting in
    ``counter``), or a SIGKILL of the group ``kill_after`` seconds after its start."""
    env = {k: v for k, v in os.environ.items() if k != "SNAKE_COSIM_FAULT"}
    if fault:
        env["SNAKE_COSIM_FAULT"] = fault if counter is None else f"{fault}:{counter}"
    proc = subprocess.Popen([sys.executable, "-m", "snake_cli", "sweep", str(ssp), *GRID, "--out", str(out)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    if kill_after is not None:
        try:
            proc.wait(timeout=kill_after)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr + stdout


def folder_state(out: Path) -> dict:
    """What a sweep folder holds, wall times aside: {file name: its content, decoded}."""
    state = {}
    for path in sorted((out / "variants").iterdir()):
        if path.suffix == ".npz":
            with np.load(path) as data:
                state[path.name] = {k: data[k].tobytes() for k in data.files}
        elif path.name.endswith(".meta.json"):
            state[path.name] = {k: v for k, v in json.loads(path.read_text()).items() if k not in TIME_FIELDS}
        else:
            state[path.name] = path.read_bytes()
    state["runs.json"] = json.loads((out / "runs.json").read_text())
    with open(out / "summary.csv", newline="") as f:
        state["summary.csv"] = [{k: v for k, v in row.items() if k not in TIME_FIELDS} for row in csv.DictReader(f)]
    return state


@pytest.fixture(scope="module")
def reference(ssp_path, tmp_path_factory):
    """The fault-free sweep's folder state, and the number of write points it passed."""
    out, counter = tmp_path_factory.mktemp("reference") / "sweep", tmp_path_factory.mktemp("count") / "n"
    code, stderr = sweep(ssp_path, out, "count", counter)
    assert code == 0, stderr
    return folder_state(out), int(counter.read_text())


def test_the_sweeps_writes_pass_the_points_the_harness_kills_at(reference):
    assert reference[1] == POINTS and len(KILL_AT) >= 20


def assert_resumes_to_the_reference(ssp_path, out: Path, reference):
    """The same command again: it completes, says how many variants it found done, and the
    folder is the fault-free sweep's."""
    done = [m for m in out.glob("variants/*.meta.json") if json.loads(m.read_text()).get("status") == "ok"]
    code, said = sweep(ssp_path, out)
    assert code == 0, said
    assert (f"{len(done)} found done in the folder, not run again" in said) == bool(done), said
    assert not [p.name for p in out.rglob("*.part")]
    assert folder_state(out) == reference[0]


@pytest.mark.parametrize("k", KILL_AT)
def test_a_sweep_killed_at_any_point_of_its_writes_resumes_to_the_fault_free_folder(ssp_path, reference, tmp_path, k):
    code, _ = sweep(ssp_path, tmp_path / "sweep", f"kill@{k}", tmp_path / "n")
    assert code == -signal.SIGKILL
    assert_resumes_to_the_reference(ssp_path, tmp_path / "sweep", reference)


@pytest.mark.parametrize("draw", range(3))
def test_a_sweep_killed_at_a_random_instant_resumes_to_the_fault_free_folder(ssp_path, reference, tmp_path, draw):
    """Instants drawn (seeded) over the sweep's first second, start-up included (a sweep that
    ends before its instant is not killed: it must then be the fault-free one already)."""
    instant = random.Random(draw).uniform(0.3, 1.0)
    code, stderr = sweep(ssp_path, tmp_path / "sweep", kill_after=instant)
    assert code in (0, -signal.SIGKILL), stderr
    if (tmp_path / "sweep").exists():
        assert_resumes_to_the_reference(ssp_path, tmp_path / "sweep", reference)


@pytest.mark.parametrize("k", [1, 8, 14, 32])
def test_a_full_disk_stops_the_sweep_with_one_line_and_the_rerun_completes_it(ssp_path, reference, tmp_path, k):
    """ENOSPC at the K-th point (the folder's runs.json made, a result file being written, a
    record made, the summary written): one line naming the file and the cause, exit 2; every variant the
    folder records as done has its files whole; run again, the sweep completes, equal to the
    fault-free one."""
    out = tmp_path / "sweep"
    code, stderr = sweep(ssp_path, out, f"enospc@{k}", tmp_path / "n")
    lines = stderr.strip().splitlines()
    assert code == 2 and len(lines) == 1, stderr
    assert lines[0].startswith("error: ") and "No space left on device" in lines[0] and str(out) in lines[0]
    for record in (out / "variants").glob("*.meta.json"):
        meta = json.loads(record.read_text())
        for name, size in meta.get("files", {}).items():
            assert (out / "variants" / name).stat().st_size == size, name
    assert_resumes_to_the_reference(ssp_path, out, reference)


def test_a_sweep_on_a_real_full_filesystem_stops_with_one_line_and_completes_once_space_is_freed(
        ssp_path, reference, tmp_path):
    """A tmpfs of 80 KB holds about one variant's files (about 50 KB each): the sweep stops
    with one line naming the file and the cause, exit 2; grown to 2 MB (the space freed), the
    same command completes it, equal to the fault-free sweep."""
    from tests.skip_conditions import cannot_mount_tmpfs
    if cannot_mount_tmpfs():
        pytest.skip("a size-limited tmpfs cannot be mounted here (not root, or no mount)")
    disk = tmp_path / "disk"
    disk.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=80k", "tmpfs", str(disk)], check=True)
    try:
        out = disk / "sweep"
        code, stderr = sweep(ssp_path, out)
        lines = stderr.strip().splitlines()
        assert code == 2 and len(lines) == 1 and "No space left on device" in lines[0], stderr
        assert str(out) in lines[0]
        subprocess.run(["mount", "-o", "remount,size=2m", str(disk)], check=True)
        assert_resumes_to_the_reference(ssp_path, out, reference)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


@pytest.mark.parametrize("k", [1, 2])
def test_a_full_disk_leaves_no_partial_result_of_a_run(ssp_path, tmp_path, k):
    """``run --out``: ENOSPC as its CSV's temporary file is made, or once it is written: one
    line naming the file, exit 2, and nothing where the result should be."""
    env = {**os.environ, "SNAKE_COSIM_FAULT": f"enospc@{k}:{tmp_path / 'n'}"}
    out = tmp_path / "r.csv"
    proc = subprocess.run([sys.executable, "-m", "snake_cli", "run", str(ssp_path), "--stop", "0.2", "--out",
                           str(out)], env=env, capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "No space left on device" in lines[0], proc.stderr
    assert str(out) in lines[0] and not out.exists() and not list(tmp_path.glob(".*.part"))


def test_a_worker_that_dies_once_is_replaced_and_its_variant_run_again(ssp_path, reference, tmp_path):
    """The worker that starts the second variant (its warm-up is the first) kills itself
    (SIGKILL): the pool restarts, the variants lost with it run again alone, and the sweep ends
    as the fault-free one."""
    out = tmp_path / "sweep"
    code, said = sweep(ssp_path, out, "die@2", tmp_path / "n")
    assert code == 0 and "3 variants, 0 failed" in said, said
    assert folder_state(out) == reference[0]


def test_a_variant_that_kills_its_worker_every_time_is_recorded_failed_and_the_sweep_goes_on(
        ssp_path, reference, tmp_path):
    """alpha = 0.4 kills every worker that starts it: it runs twice (the second time alone),
    is recorded failed with the cause, and the other two variants finish as in the fault-free
    sweep."""
    out = tmp_path / "sweep"
    code, said = sweep(ssp_path, out, 'die-when@"controller.alpha": 0.4', None)
    assert code == 0, said
    assert "3 variants, 1 failed" in said
    with open(out / "summary.csv", newline="") as f:
        rows = {row["controller.alpha"]: row for row in csv.DictReader(f)}
    assert rows["0.4"]["status"] == "failed" and "worker process died twice" in rows["0.4"]["reason"]
    assert rows["0.3"]["status"] == rows["0.5"]["status"] == "ok"
    state = folder_state(out)
    for name, content in reference[0].items():
        if name != "summary.csv" and not name.startswith(rows["0.4"]["id"]):
            assert state[name] == content, name
