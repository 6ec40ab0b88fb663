"""A fit record's ``.meta.json`` is read or refused, never ignored: a unit other than the
archive's (time included) is refused, naming it; a malformed file is refused, naming it; a
record of another archive or set is fitted with a warning that says so."""
from __future__ import annotations

import json
import warnings

import pytest

from cosim.system import as_system
from studies.fit import FitError, read_record

ROWS = "time,plant.w_x\n0.0,0.0\n0.5,0.1\n1.0,0.2\n"


@pytest.fixture
def record(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text(ROWS)
    return path


@pytest.mark.parametrize("column,unit", [("time", "ms"), ("time", "min"), ("plant.w_x", "mm"),
                                         ("plant.w_x", "km")])
def test_a_unit_other_than_the_archives_is_refused_naming_column_and_units(ssp_path, record, column, unit):
    record.with_suffix(".meta.json").write_text(json.dumps({"units": {column: unit}}))
    ours = "s" if column == "time" else "m"
    with pytest.raises(FitError, match=rf"column '{column}' is in '{unit}', the archive's in '{ours}'"):
        read_record(record, as_system(ssp_path), 20.0)


@pytest.mark.parametrize("text", ["{", "[1, 2]", '{"units": ["m"]}', "\ufffe"])
def test_a_malformed_metadata_file_is_refused_naming_it(ssp_path, record, text):
    record.with_suffix(".meta.json").write_text(text)
    with pytest.raises(FitError, match=r"r\.meta\.json: "):
        read_record(record, as_system(ssp_path), 20.0)


def test_the_archives_own_units_are_taken(ssp_path, record):
    record.with_suffix(".meta.json").write_text(json.dumps({"units": {"time": "s", "plant.w_x": "m"}}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_record(record, as_system(ssp_path), 20.0).notes == []


@pytest.mark.parametrize("meta,said", [({"ssp": "/elsewhere/other.ssp"}, "names the archive other.ssp"),
                                       ({"parameter_set": "straight_gait"}, "names the set 'straight_gait'")])
def test_a_record_of_another_archive_or_set_warns(ssp_path, record, meta, said):
    record.with_suffix(".meta.json").write_text(json.dumps(meta))
    with pytest.warns(UserWarning, match=said):
        notes = read_record(record, as_system(ssp_path), 20.0, parameter_set="closed_loop").notes
    assert any(said in n for n in notes)
