"""#31: the hostile trial (scripts/hostile_trial.py, 130 cases, 5 or more per class of the
issue) against this run's build: every case ends as the rules of docs/reliability.md promise."""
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
    unexpected = [f"class {c.cls}, {c.name}: {why}" for c in cases if (why := trial.run_case(c)) is not None]
    assert unexpected == []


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
