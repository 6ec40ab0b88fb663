"""simulate() keeps the loaded FMUs of an archive and resets them for the next run:
the results must be the bytes fresh instances give, a failed run must not leak into the next,
and 200 runs in one process must not grow its memory (the soak)."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from cosim import pool
from cosim.master import SimulationError, release_loaded, simulate


def csv_bytes(ssp, tmp_path, name, parameter_set, reuse, **kw):
    out = tmp_path / f"{name}.csv"
    simulate(ssp, parameter_set, output=out, reuse=reuse, stop_time=2.0, **kw)
    return out.read_bytes()


def test_reused_instances_give_the_bytes_of_fresh_ones(ssp_path, tmp_path):
    release_loaded()
    fresh = {s: csv_bytes(ssp_path, tmp_path, f"fresh_{s}", s, reuse=False)
             for s in ("closed_loop", "turning_gait")}
    assert not pool._idle                          # reuse=False kept nothing
    runs = ["closed_loop", "turning_gait", "closed_loop", "turning_gait"]
    reused = [csv_bytes(ssp_path, tmp_path, f"reused_{k}", s, reuse=True) for k, s in enumerate(runs)]
    (loaded,) = pool._idle.values()
    assert loaded.runs == len(runs)                  # one instantiation, four runs
    for s, data in zip(runs, reused):
        assert data == fresh[s], s
    # a start value changes the run it is given to, and only that one
    other = csv_bytes(ssp_path, tmp_path, "v_ref", "closed_loop", reuse=True,
                      start_values={"controller.v_ref": 0.5})
    assert other != fresh["closed_loop"]
    assert csv_bytes(ssp_path, tmp_path, "again", "closed_loop", reuse=True) == fresh["closed_loop"]
    release_loaded()
    assert not pool._idle


def test_a_failed_run_frees_the_instances_and_the_next_run_is_clean(ssp_path, tmp_path):
    release_loaded()
    fresh = csv_bytes(ssp_path, tmp_path, "fresh", "closed_loop", reuse=False)
    csv_bytes(ssp_path, tmp_path, "warm", "closed_loop", reuse=True)
    with pytest.raises(SimulationError, match="numerical blow-up"):
        simulate(ssp_path, "closed_loop", start_values={"controller.Kp_phi": 1e300}, stop_time=2.0)
    assert not pool._idle                          # the failed system was freed, not kept
    assert csv_bytes(ssp_path, tmp_path, "after", "closed_loop", reuse=True) == fresh
    release_loaded()


SOAK = textwrap.dedent("""
    import sys
    from cosim.master import simulate

    def rss_kb():
        return int(next(l.split()[1] for l in open("/proc/self/status") if l.startswith("VmRSS")))

    ssp = sys.argv[1]
    for k in range(20):                              # warm-up: caches, allocator pools
        simulate(ssp, "closed_loop", start_values={"controller.v_ref": 0.5 + 0.001 * k}, stop_time=0.5)
    before = rss_kb()
    for k in range(200):
        simulate(ssp, "closed_loop", start_values={"controller.v_ref": 0.6 + 0.002 * k}, stop_time=0.5)
    print(before, rss_kb())
""")


@pytest.mark.slow
def test_200_consecutive_variants_in_one_process_grow_rss_by_less_than_10_percent(ssp_path):
    out = subprocess.run([sys.executable, "-c", SOAK, str(ssp_path)], capture_output=True,
                         text=True, timeout=600, check=True)
    before, after = map(int, out.stdout.split())
    assert after < 1.10 * before, (before, after)
