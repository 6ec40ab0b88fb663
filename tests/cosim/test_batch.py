"""cosim.batch.run_batch: many variants of one archive in one process. Each variant's signals
are its own run's (the same as simulate() with its values), a failing variant is a record and
the batch goes on, and a signal that is no connector is refused naming it."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.batch import run_batch
from cosim.master import simulate
from cosim.system import as_system

SIGNALS = ["plant.w_x", "plant.w_y", "controller.u[2]"]
VARIANTS = [{"plant.c_t": 0.2}, {"plant.c_t": 0.9, "plant.m": 1.4}, {}]


def test_each_variant_gives_its_own_runs_signals_in_order(ssp_path):
    runs = run_batch(ssp_path, VARIANTS, "closed_loop", SIGNALS, stop_time=2.0)
    assert [r.status for r in runs] == ["ok"] * len(VARIANTS)
    for values, run in zip(VARIANTS, runs):
        alone = simulate(ssp_path, "closed_loop", start_values=as_system(ssp_path).resolve(values), stop_time=2.0)
        assert set(run.signals) == {"time", *SIGNALS}
        for name in ["time", *SIGNALS]:
            assert np.array_equal(run.signals[name], alone[name]), (values, name)
    # the variants differ from each other: a batch that reused one run would fail above
    assert not np.array_equal(runs[0].signals["plant.w_x"], runs[1].signals["plant.w_x"])


def test_without_signals_each_run_keeps_its_whole_result(ssp_path):
    run = run_batch(ssp_path, [{"plant.c_t": 0.2}], "closed_loop", None, stop_time=0.5)[0]
    alone = simulate(ssp_path, "closed_loop", start_values=as_system(ssp_path).resolve({"plant.c_t": 0.2}),
                     stop_time=0.5)
    assert run.signals == {} and run.result.dtype.names == alone.dtype.names
    assert all(np.array_equal(run.result[n], alone[n]) for n in alone.dtype.names)


def test_a_failing_variant_is_a_record_and_the_batch_goes_on(ssp_path):
    """A joint gain far past the sampled loop's stability blows the run up: that variant is
    "failed" with its error and the rows up to the failure; the next variant runs."""
    runs = run_batch(ssp_path, [{"controller.Kd_phi": 1e9}, {"plant.c_t": 0.2}], "closed_loop", SIGNALS,
                     stop_time=2.0)
    assert [r.status for r in runs] == ["failed", "ok"]
    assert runs[0].error and runs[0].exception is not None
    assert len(runs[0].signals["time"]) < len(runs[1].signals["time"])
    assert runs[1].values == as_system(ssp_path).resolve({"plant.c_t": 0.2})


def test_a_signal_that_is_no_connector_is_refused_naming_it(ssp_path):
    with pytest.raises(ValueError, match=r"signal 'plant\.nope' is not a connector of system\.ssp"):
        run_batch(ssp_path, [{}], "closed_loop", ["plant.w_x", "plant.nope"])
