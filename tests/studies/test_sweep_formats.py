"""A sweep's variant results as CSV (the default) or npz: the same numbers either way."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.results import read_result, write_result
from studies.sweep import run_sweep


@pytest.mark.slow
def test_npz_and_csv_sweeps_hold_the_same_signals(ssp_path, tmp_path):
    variants = [{"alpha": 0.4}, {"alpha": 0.6}]
    kept = {}
    for fmt in ("csv", "npz"):
        rows = run_sweep(ssp_path, variants, tmp_path / fmt, workers=1, progress=False,
                         result_format=fmt)
        assert [r["status"] for r in rows] == ["ok", "ok"]
        files = sorted((tmp_path / fmt / "variants").glob(f"*.{fmt}"))
        assert len(files) == 2
        kept[fmt] = {f.stem: read_result(f) for f in files}
    assert kept["csv"].keys() == kept["npz"].keys()
    for vid, a in kept["npz"].items():
        b = kept["csv"][vid]
        assert a.dtype.names == b.dtype.names
        for name in a.dtype.names:          # CSV keeps 17 digits: the same doubles
            assert np.array_equal(a[name], b[name]), name


def test_a_result_is_written_only_as_csv_or_npz(tmp_path):
    data = np.zeros(2, dtype=[("time", float), ("x", float)])
    with pytest.raises(ValueError, match="it is written as .csv, .npz"):
        write_result(data, tmp_path / "r.parquet")
    with pytest.raises(ValueError, match="result_format='parquet' is invalid"):
        run_sweep("build/system.ssp", [{}], tmp_path / "s", result_format="parquet")
