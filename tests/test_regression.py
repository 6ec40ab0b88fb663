"""The paper's runs are the project's regression anchor.

``tests/data/<set>.csv.gz`` were written by ``snake-cosim run build/system.ssp --set <set>
--out <set>.csv`` at commit 907302e, with the numpy plant. With the numpy plant and controller
forced (``kernel="numpy"``) a fresh run must
give the same text (``%.17g``) in every one of the reference's columns, in the same order;
columns added since come after: the plant's peg-contact outputs, zero on the paper's
ground, and its step counters, one RK4 step per row and none rejected (the paper's
sets pin integrator = 0), and the controller's curvature feed-forward, zero without
a curvature input. With the compiled kernels (the default build), whose plant differs
from numpy by round-off (an O(n) solve for numpy's dense LU, other summation orders), every
column agrees to 1e-9 of its largest magnitude: round-off of 1e-16 per step, grown over 2000
steps of a stable closed loop.
"""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from cosim.master import simulate

DATA = Path(__file__).with_name("data")
#: columns added since: zero on the paper's ground, and the plant's step counters
#:: the paper's runs pin RK4, one step per 10 ms, none rejected; the feed-forward
#: gamma_ff, zero: system.ssp leaves curvature_in unconnected; the contact sensing
#: per link, zero without pegs
ZERO_SINCE = {"plant.contact_force_x", "plant.contact_force_y", "plant.contact_count",
              "controller.gamma_ff"} | {f"plant.contact_{k}[{i}]" for k in ("force_t", "force_n", "position")
                                        for i in range(1, 7)}
ADDED_SINCE = ZERO_SINCE | {"plant.steps_taken", "plant.steps_rejected"}


def columns(text: bytes):
    lines = text.decode().splitlines()
    header = lines[0].split(",")
    cells = [line.split(",") for line in lines[1:]]
    return {name: [row[j] for row in cells] for j, name in enumerate(header)}, header


PAPER_SETS = ["straight_gait", "turning_gait", "closed_loop"]


def run_against_reference(ssp, tmp_path, parameter_set):
    out = tmp_path / f"{parameter_set}.csv"
    simulate(ssp, parameter_set, output=out)
    expected, expected_header = columns(gzip.decompress((DATA / f"{parameter_set}.csv.gz").read_bytes()))
    actual, actual_header = columns(out.read_bytes())
    assert [h for h in actual_header if h in expected] == expected_header
    assert set(actual_header) - set(expected_header) == ADDED_SINCE
    for name in ZERO_SINCE | {"plant.steps_rejected"}:
        assert set(actual[name]) == {"0"}, name
    assert actual["plant.steps_taken"] == [str(k) for k in range(len(actual["plant.steps_taken"]))]
    return actual, expected, expected_header


def blas_core() -> str:
    """The name of the kernels numpy's OpenBLAS picked for this CPU ("?" where unknown)."""
    import ctypes
    import glob
    import os
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "libscipy_openblas64_*"))
    try:
        get = ctypes.CDLL(libs[0]).scipy_openblas_get_corename64_
    except (IndexError, OSError, AttributeError):
        return "?"
    get.restype = ctypes.c_char_p
    return get().decode()


def worst_difference(actual, expected, header):
    """(max over columns of max |a - b| / max |b|, that column)."""
    def err(name):
        a, b = np.array(actual[name], float), np.array(expected[name], float)
        return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))
    return max((err(name), name) for name in header)


@pytest.mark.slow
@pytest.mark.parametrize("parameter_set", PAPER_SETS)
def test_paper_runs_with_the_numpy_plant_are_bit_identical_where_blas_rounds_alike(numpy_built, tmp_path,
                                                                                  parameter_set):
    """Value for value where numpy computes as on the machine that wrote tests/data. The numpy
    plant's matrix products and its solve run in OpenBLAS, which picks its kernels by CPU: where
    they round otherwise (seen: AMD EPYC, OpenBLAS's "Haswell" kernels, against the Intel Xeon
    that wrote the reference) the first step already differs, and no choice of the project's can
    give the reference's bits. There the test asserts what does hold: the first step differs by
    round-off only, at most 4 units in the last place of the column's scale (one RK4 step of
    the dense solve: each BLAS kernel's own summation order moves a result by an ulp or so; 1.1
    ulp seen on AMD EPYC), and the whole runs stay within the 1e-12 of the test below. It never
    skips."""
    actual, expected, header = run_against_reference(numpy_built["ssp"], tmp_path, parameter_set)
    first_step = [name for name in header if actual[name][:2] != expected[name][:2]]
    if not first_step:
        for name in header:
            assert actual[name] == expected[name], name
        return
    ulp = np.finfo(float).eps
    for name in first_step:
        a, b = np.array(actual[name][:2], float), np.array(expected[name][:2], float)
        scale = max(float(np.abs(np.array(expected[name], float)).max()), 1e-300)
        assert float(np.abs(a - b).max()) <= 4 * ulp * scale, (name, blas_core())


@pytest.mark.slow
@pytest.mark.parametrize("parameter_set", PAPER_SETS)
def test_paper_runs_with_the_numpy_plant_agree_with_the_reference_to_1e_12(numpy_built, tmp_path,
                                                                          parameter_set):
    """On any CPU: every column within 1e-12 of its largest magnitude (BLAS round-off, 1e-16 a
    step, grown over 2000 steps; measured on AMD EPYC: 1.7e-14 at most, in the closed loop's
    gamma), a thousand times tighter than the compiled kernels' bound."""
    actual, expected, header = run_against_reference(numpy_built["ssp"], tmp_path, parameter_set)
    worst, column = worst_difference(actual, expected, header)
    assert worst <= 1e-12, column


@pytest.mark.parametrize("parameter_set", PAPER_SETS)
def test_paper_runs_with_the_kernel_agree_with_the_reference_to_1e_9(ssp_path, tmp_path,
                                                                     parameter_set):
    actual, expected, header = run_against_reference(ssp_path, tmp_path, parameter_set)
    worst = 0.0
    for name in header:
        a, b = np.array(actual[name], float), np.array(expected[name], float)
        scale = max(np.abs(b).max(), 1e-300)
        worst = max(worst, np.abs(a - b).max() / scale)
        assert np.abs(a - b).max() <= 1e-9 * scale, name
    assert worst > 0.0      # the kernel ran: numpy would be bit-identical (test above)


#: 20 s of the obstacle_aided set, recorded by the native build of commit 0611dfc, whose
#: contact search scanned every peg (the grid came after it): the columns of the body and of
#: its contacts
OBSTACLE_RECORD = DATA / "obstacle_aided.csv.gz"


def test_the_contact_search_leaves_the_obstacle_run_as_a_scan_of_every_peg_made_it(obstacle_ssp, tmp_path):
    """The grid search changes which pegs are looked at, not one sum: the run among 188 pegs
    agrees with the scan's record to 1e-9 of each column's largest magnitude (the compiled
    builds' bound; on the machine that recorded it, the text is the same)."""
    out = tmp_path / "obstacle_aided.csv"
    simulate(obstacle_ssp, "obstacle_aided", stop_time=20.0, output=out)
    expected, header = columns(gzip.decompress(OBSTACLE_RECORD.read_bytes()))
    actual, _ = columns(out.read_bytes())
    assert len(actual["time"]) == len(expected["time"]) == 2001
    assert float(max(expected["plant.contact_count"], key=float)) > 0       # the run touches pegs
    for name in header:
        a, b = np.array(actual[name], float), np.array(expected[name], float)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(b).max(), 1e-300), name
