"""How the sweep's own workers run: chunks of variants sized by their wall time, each
variant's files written by a thread while the next one steps (the record last, an error kept
for the caller), the npz written from the rows' memory as np.savez lays it out, and the C
loop's calls sized by their time."""
from __future__ import annotations

import io
import threading
import time
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.loop import next_chunk
from cosim.results import _write_npz_rows
from cosim.stepper import CALL_SECONDS
from studies.sweep.backends import CHUNK_SECONDS, MAX_CHUNK, chunk_size
from studies.sweep.outputs import BackgroundWriter


@settings(max_examples=300, deadline=None)
@given(walls=st.lists(st.floats(1e-7, 100.0), max_size=80), waiting=st.integers(1, 10**6),
       workers=st.integers(1, 64))
def test_a_chunk_holds_about_chunk_seconds_of_variants_and_leaves_work_for_every_worker(walls, waiting, workers):
    n = chunk_size(walls, waiting, workers)
    assert 1 <= n <= MAX_CHUNK
    if not walls:
        assert n == 1                                  # nothing known yet: one variant
        return
    assert n <= max(1, waiting // (2 * workers))       # two more chunks a worker
    recent = sorted(walls[-32:])
    median = recent[len(recent) // 2]                  # of the last 32 variants
    if n > 1:
        assert n * median <= CHUNK_SECONDS * (1 + 1e-9)    # a chunk of one may take longer
    if n < MAX_CHUNK and n < waiting // (2 * workers):
        assert (n + 1) * median > CHUNK_SECONDS * (1 - 1e-9)   # the largest that fits


@settings(max_examples=300, deadline=None)
@given(size=st.integers(1, 10**6), seconds=st.floats(0.0, 100.0))
def test_the_c_loop_calls_last_about_call_seconds_and_grow_at_most_tenfold(size, seconds):
    n = next_chunk(size, seconds)
    assert 1 <= n <= 10 * size
    per_step = max(seconds, 1e-9) / size
    if 1 < n < 10 * size:
        assert n * per_step <= CALL_SECONDS * (1 + 1e-9) and (n + 1) * per_step > CALL_SECONDS * (1 - 1e-9)


def test_the_writer_runs_jobs_in_order_in_another_thread_within_its_byte_budget():
    done, threads = [], set()
    gate = threading.Event()

    def write(i):
        gate.wait()
        threads.add(threading.get_ident())
        done.append(i)

    with BackgroundWriter(write, budget=100) as writer:
        t0 = time.perf_counter()
        for i in range(3):                 # 3 x 30 bytes fit: no waiting
            writer.put(i, nbytes=30)
        assert time.perf_counter() - t0 < 1.0 and not done
        blocked = threading.Thread(target=writer.put, args=(3,), kwargs={"nbytes": 30})
        blocked.start()
        blocked.join(0.2)
        assert blocked.is_alive()           # a fourth would pass the budget: it waits for room
        gate.set()
        blocked.join()
        writer.put(4, nbytes=1000)          # larger than the budget: alone, it may
    assert done == [0, 1, 2, 3, 4] and threading.get_ident() not in threads


def test_a_write_error_reaches_the_caller_and_later_jobs_are_not_written():
    done = []

    def write(i):
        if i == 1:
            raise OSError(28, "No space left on device")
        done.append(i)

    with pytest.raises(OSError, match="No space left"):
        with BackgroundWriter(write) as writer:
            for i in range(4):
                writer.put(i)
                time.sleep(0.01)
    assert done == [0]


@settings(max_examples=60, deadline=None)
@given(columns=st.integers(1, 200), rows=st.integers(0, 40), seed=st.integers(0, 2**32 - 1))
def test_the_npz_is_what_np_savez_writes_and_np_load_reads(columns, rows, seed):
    """Same archive layout (one stored member result.npy, the same size) and the same values
    bit for bit, NaN and infinities included, for any number of columns and rows."""
    data = np.random.default_rng(seed).normal(size=(rows, 1 + columns))
    if rows:
        data[0, -1], data[-1, 0] = np.nan, -np.inf
    result = data.view([("time", "f8")] + [(f"c[{i}]", "f8") for i in range(columns)]).reshape(rows)
    ours, reference = io.BytesIO(), io.BytesIO()
    _write_npz_rows(ours, result)
    np.savez(reference, result=result)
    assert len(ours.getvalue()) == len(reference.getvalue())
    with zipfile.ZipFile(ours) as z:
        assert [(i.filename, i.compress_type) for i in z.infolist()] == [("result.npy", zipfile.ZIP_STORED)]
    ours.seek(0)
    with np.load(ours) as z:
        back = z["result"]
    assert back.dtype == result.dtype and back.shape == result.shape
    assert back.tobytes() == result.tobytes()


def test_variants_whose_worker_always_dies_are_recorded_failed_and_the_sweep_goes_on(tmp_path):
    """A worker process that dies at every chunk (what an FMU that crashes its host does): the
    pool restarts, each variant runs again alone, dies again, and is recorded failed with the
    cause; the sweep returns, no BrokenProcessPool traceback."""
    from types import SimpleNamespace

    from studies.sweep.backends import _run_chunks
    from studies.sweep.pool import LocalPool

    class Crashing:
        """The sweep's pool with every chunk replaced by the worker's death."""

        def __init__(self, pool):
            self.pool, self.workers, self.restarts = pool, 1, 0

        def submit(self, module, function, *args):
            return self.pool.submit("os", "_exit", 3)

        def restart(self, ssp):
            self.restarts += 1
            self.pool.restart(ssp)

    finished = {}
    with LocalPool(1) as pool:
        crashing = Crashing(pool)
        _run_chunks(crashing, "unused.ssp", None, [("a", {}), ("b", {})],
                    lambda vid, record, result, written: finished.update({vid: record}), 10.0,
                    SimpleNamespace(folder=str(tmp_path)), [0])
    assert set(finished) == {"a", "b"}
    for record in finished.values():
        assert record["status"] == "failed" and "worker process died twice" in record["reason"]
    assert crashing.restarts == 3        # the chunks in flight, then each variant alone


DAMAGE = {
    "none": lambda v: None,
    "result cut short": lambda v: v.with_suffix(".npz").write_bytes(v.with_suffix(".npz").read_bytes()[:100]),
    "result empty (a power cut before write-back)": lambda v: v.with_suffix(".npz").write_bytes(b""),
    "result missing": lambda v: v.with_suffix(".npz").unlink(),
    "parameter set empty": lambda v: v.with_suffix(".ssv").write_bytes(b""),
    "record cut short": lambda v: v.with_suffix(".meta.json").write_text(
        v.with_suffix(".meta.json").read_text()[:50]),
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_resume_runs_again_exactly_the_variants_whose_files_are_not_what_their_record_lists(
        ssp_path, tmp_path, damage):
    """The per-variant files are not fsync'd one by one: what a power cut can leave (a file
    empty, short or missing, a record cut short) makes a resumed sweep run that variant again,
    and only that one; its files are then whole."""
    from studies.sweep import run_sweep
    variants = [{"v_ref": v, "stop_time": 0.5} for v in (0.5, 0.6)]
    first = run_sweep(ssp_path, variants, tmp_path, base_set="closed_loop", workers=1, progress=False,
                      result_format="npz")
    folder = tmp_path / "variants"
    damaged, kept = (folder / f"{first[0]['id']}.x", folder / f"{first[1]['id']}.meta.json")
    kept_bytes = kept.read_bytes()
    record = json_of(damaged.with_suffix(".meta.json"))
    assert record["files"] == {f"{first[0]['id']}.ssv": damaged.with_suffix(".ssv").stat().st_size,
                               f"{first[0]['id']}.npz": damaged.with_suffix(".npz").stat().st_size}
    DAMAGE[damage](damaged)
    again = run_sweep(ssp_path, variants, tmp_path, base_set="closed_loop", workers=1, progress=False,
                      result_format="npz")
    assert kept.read_bytes() == kept_bytes                                  # kept as it was
    assert (again[0]["wall_s"] == first[0]["wall_s"]) == (damage == "none")  # run again, or not
    with np.load(damaged.with_suffix(".npz")) as z:
        assert len(z["result"]) == 1 + round(0.5 / 0.01)                    # whole again
    assert json_of(damaged.with_suffix(".meta.json"))["files"] == again[0]["files"]


def json_of(path):
    import json
    return json.loads(path.read_text())
