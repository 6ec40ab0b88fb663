"""The hostile trial (scripts/hostile_trial.py, 5 or more cases per class) against this
run's build: every case ends as the rules of docs/reliability.md promise, its files checked
byte for byte before and after."""
from __future__ import annotations

import importlib.util
import sys
from collections import Counter
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "hostile_trial.py"


def _trial():
    spec = importlib.util.spec_from_file_location("hostile_trial", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_every_hostile_case_ends_as_the_rules_promise(built):
    trial = _trial()
    cases = trial.cases(Path(built["ssp"]).parent)
    per_class = Counter(c.cls for c in cases)
    assert len(cases) >= 100 and all(per_class[k] >= 5 for k in trial.CLASSES), per_class
    build = Path(built["ssp"]).parent
    before = trial.snapshot(build)
    unexpected = [f"class {c.cls}, {c.name}: {why}" for c in cases if (why := trial.run_case(c, build)) is not None]
    assert unexpected == []
    assert trial.changed(before, trial.snapshot(build)) == []          # the archives' bytes, as they were


def test_the_trial_judges_what_it_sees():
    """The judge is not a rubber stamp: an error where a warning was promised, a second line,
    a warning on an 'ok' case, a missing text each fail."""
    trial = _trial()
    case = trial.Case(3, "x", ["run"], "warn", "stick-slip")
    assert trial.judge(case, 0, b"", "warning: plant: stick-slip ...\n", Path(".")) is None
    assert trial.judge(case, 2, b"", "warning: plant: stick-slip ...\nerror: x\n", Path(".")) is not None
    assert trial.judge(case, 0, b"", "warning: plant: other\n", Path(".")) is not None
    ok = trial.Case(1, "x", ["run"], "ok")
    assert trial.judge(ok, 0, b"", "warning: a\n", Path(".")) is not None
    refused = trial.Case(4, "x", ["run"], "error", "no effect")
    assert trial.judge(refused, 2, b"", "error: would have no effect\n", Path(".")) is None
    assert trial.judge(refused, 2, b"", "Traceback\nerror: would have no effect\n", Path(".")) is not None
    assert trial.judge(refused, 0, b"", "", Path(".")) is not None


def test_the_trial_sees_a_file_changed_written_or_removed(tmp_path):
    """The byte-for-byte check is not a rubber stamp either: a refused case that writes into its
    folder, and any case that touches the watched build folder, are unexpected."""
    trial = _trial()
    (tmp_path / "a.csv").write_bytes(b"1,2\n")
    before = trial.snapshot(tmp_path)
    (tmp_path / "a.csv").write_bytes(b"1,3\n")
    (tmp_path / "b.csv").write_bytes(b"")
    assert trial.changed(before, trial.snapshot(tmp_path)) == ["changed a.csv", "written b.csv"]
    (tmp_path / "a.csv").unlink()
    assert "removed a.csv" in trial.changed(before, trial.snapshot(tmp_path))
    writes = trial.Case(1, "x", ["run"], "error", "no such")

    def runner(argv, folder):
        (folder / "left.csv").write_text("half")
        return 2, b"", "error: no such thing\n"
    original = trial._run_cli
    trial._run_cli = runner
    try:
        assert trial.run_case(writes) == "refused, yet its folder changed: ['written left.csv']"
        watched = tmp_path / "build"
        watched.mkdir()
        touches = trial.Case(1, "y", ["run"], "ok")
        trial._run_cli = lambda argv, folder: ((watched / "x").write_text("1"), (0, b"", ""))[1]
        assert trial.run_case(touches, watched).startswith("the build folder changed: ['written x']")
    finally:
        trial._run_cli = original
