"""Unchanged behaviour: every column of every set of both archives (the
native FMUs, n = 6) is bit for bit what it was on main before the restructuring (b043681),
hashed by tests/set_hashes.py into tests/data/set_hashes.json. Sets and columns added since
may be there too (the regression rule: new columns may be added)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.set_hashes import archive_hashes

RECORDED = json.loads((Path(__file__).with_name("data") / "set_hashes.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("archive", sorted(RECORDED))
def test_every_column_of_every_set_is_bit_for_bit_as_recorded(built, archive):
    if built["flavour"] != "native":
        pytest.skip("the hashes are of the native FMUs (no C compiler here)")
    key = "ssp" if archive == "system.ssp" else "path_following_ssp"
    actual = archive_hashes(Path(built[key]))
    assert set(RECORDED[archive]) <= set(actual)
    changed = {(s, c) for s, columns in RECORDED[archive].items() for c, h in columns.items()
               if actual[s].get(c) != h}
    assert changed == set()
