"""A sweep's folder holds only what sweeps write: on resume, a file in ``variants/`` that is no
variant record is refused before the first variant, naming it and what is wrong, and left in
place byte for byte; a variant record of an earlier sweep is kept in the summary."""
from __future__ import annotations

import json

import pytest

from studies.sweep import run_sweep
from studies.sweep.outputs import record_problem

FOREIGN = {"not JSON": "{", "a list": "[1, 2]", "no values": '{"status": "ok"}',
           "no status": '{"values": {"v_ref": 0.5}}',
           "a value that is no number": '{"values": {"v_ref": "x"}, "status": "ok"}', "empty": ""}


@pytest.mark.parametrize("what", FOREIGN)
def test_a_file_the_sweep_did_not_write_is_refused_and_left_in_place(ssp_path, tmp_path, what):
    out = tmp_path / "sw"
    (out / "variants").mkdir(parents=True)
    foreign = out / "variants" / "x.meta.json"
    foreign.write_text(FOREIGN[what])
    with pytest.raises(ValueError, match=r"x\.meta\.json: is not a variant record \(.+\): the sweep's folder"):
        run_sweep(ssp_path, [{"controller.v_ref": 0.5}], out, workers=1, progress=False)
    assert foreign.read_text() == FOREIGN[what]
    assert sorted(p.name for p in (out / "variants").iterdir()) == ["x.meta.json"]


@pytest.mark.parametrize("record,problem", [
    ({"values": {"a": 1.0}, "status": "ok"}, None), ({"values": {"a": True}, "status": "failed"}, None),
    ([], "a JSON list, not an object"), ({"status": "ok"}, "no 'values' object"),
    ({"values": {}, "status": 3}, "no 'status' text"),
    ({"values": {"a": None}, "status": "ok"}, "its value 'a' is no number")])
def test_what_makes_a_variant_record(record, problem):
    assert record_problem(record) == problem


def test_an_earlier_sweeps_record_stays_in_the_summary(ssp_path, tmp_path):
    out = tmp_path / "sw"
    run_sweep(ssp_path, [{"controller.v_ref": 0.5, "stop_time": 0.05}], out, workers=1, progress=False)
    rows = run_sweep(ssp_path, [{"controller.v_ref": 0.6, "stop_time": 0.05}], out, workers=1, progress=False)
    summary = (out / "summary.csv").read_text().splitlines()
    assert len(rows) == 1 and len(summary) == 3
    assert all(json.loads(p.read_text())["status"] for p in (out / "variants").glob("*.meta.json"))
