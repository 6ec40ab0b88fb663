"""The checks make test runs are also the pre-commit hooks, from the project's environment:
every hook is a local one (hook repositories cannot be fetched here) whose program the test
set-up installs, and each program the Makefile's test target runs before pytest is a hook."""
from __future__ import annotations

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def hooks() -> list[dict]:
    config = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text())
    assert all(repo["repo"] == "local" for repo in config["repos"])
    return [hook for repo in config["repos"] for hook in repo["hooks"]]


def test_every_hook_runs_a_program_of_the_projects_environment():
    for hook in hooks():
        program = hook["entry"].split()[0]
        assert program.startswith(".venv/bin/") and hook["language"] == "system", hook["id"]


def test_what_make_test_runs_before_pytest_is_a_hook():
    target = re.search(r"^test: .*\n((?:\t.*\n)+)", (ROOT / "Makefile").read_text(), re.M).group(1)
    before_pytest = {line.split()[0].removeprefix("$(VENV)/bin/") for line in target.splitlines()
                     if "pytest" not in line}
    hooked = {hook["entry"].split()[0].removeprefix(".venv/bin/") for hook in hooks()}
    assert before_pytest and before_pytest <= hooked
    assert "mypy" in hooked            # make test runs it in tests/test_typing.py
