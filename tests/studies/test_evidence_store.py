"""The evidence command's file: provenance (commit, dirty work tree, machine), --write as the
only way to overwrite docs/evidence.json, atomic writes under interruption, failed records kept
as failed, stale records found from their inputs."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from studies.evidence import run as evidence_run
from studies.evidence import store
from studies.evidence.catalogue import Catalogue, Probe, Spec


def _git(root, *args):
    subprocess.run(["git", *args], cwd=root, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t", "PATH": "/usr/bin:/bin"})


@pytest.fixture
def repo(tmp_path):
    root = tmp_path / "repo"
    root.mkdir()
    (root / "model.py").write_text("x = 1\n")
    _git(root, "init", "-q")
    _git(root, "add", ".")
    _git(root, "commit", "-q", "-m", "first")
    return root


def test_provenance_records_the_commit_the_machine_and_a_dirty_work_tree(repo):
    clean = store.provenance(repo)
    assert clean["dirty"] is False and len(clean["commit"]) == 12
    assert {"cpu", "cores", "python", "numpy", "fmpy"} <= set(clean["machine"])
    (repo / "model.py").write_text("x = 2\n")
    assert store.provenance(repo)["dirty"] is True
    _git(repo, "checkout", "-q", "model.py")
    (repo / "new.py").write_text("y = 1\n")          # a new file the tree does not ignore
    assert store.provenance(repo)["dirty"] is True


def test_an_input_changed_changes_the_hash_and_an_ignored_file_does_not(repo):
    before = store.inputs_hash(("*.py",), repo)
    (repo / ".gitignore").write_text("build.py\n")
    (repo / "build.py").write_text("made by a build\n")
    assert store.inputs_hash(("*.py",), repo) == before
    (repo / "model.py").write_text("x = 3\n")
    assert store.inputs_hash(("*.py",), repo) != before


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """The evidence command on a catalogue of two probes, its files in tmp_path."""
    evidence, scratch = tmp_path / "docs" / "evidence.json", tmp_path / "build" / "evidence.json"
    monkeypatch.setattr(evidence_run, "EVIDENCE", evidence)
    monkeypatch.setattr(evidence_run, "SCRATCH", scratch)
    behaviour = {"good": lambda ctx: {"a.value": 2.5}, "bad": lambda ctx: {"b.value": 1.0}}
    cat = Catalogue()
    cat.add(Probe("good", "accuracies", {"a.value": Spec("m", "a figure")}, ("pyproject.toml",),
                  lambda ctx: behaviour["good"](ctx)))
    cat.add(Probe("bad", "timings", {"b.value": Spec("s", "another")}, ("pyproject.toml",),
                  lambda ctx: behaviour["bad"](ctx)))
    monkeypatch.setattr(evidence_run, "catalogue", lambda: cat)
    return evidence, scratch, behaviour


def test_without_write_the_committed_file_is_left_as_it_was(sandbox):
    evidence, scratch, _ = sandbox
    evidence_run.run("unused.ssp", write=True, progress=False)
    committed = evidence.read_bytes()
    result = evidence_run.run("unused.ssp", progress=False)
    assert result["path"] == scratch and evidence.read_bytes() == committed
    assert json.loads(scratch.read_text())["records"]["a.value"]["value"] == 2.5


def test_a_record_holds_value_unit_command_provenance_and_inputs_hash(sandbox):
    evidence, _, _ = sandbox
    evidence_run.run("unused.ssp", write=True, progress=False)
    data = json.loads(evidence.read_text())
    record = data["records"]["a.value"]
    assert record["status"] == "ok" and record["value"] == 2.5 and record["unit"] == "m"
    assert record["command"] == "snake-cosim evidence --only good"
    assert {"date", "commit", "dirty", "machine"} <= set(record["measured"])
    assert record["inputs_sha256"] == store.inputs_hash(("pyproject.toml",))
    assert set(data["lock_sha256"]) == set(store.LOCKS)


def test_a_failed_measurement_is_written_as_failed_never_the_older_value(sandbox):
    evidence, _, behaviour = sandbox
    evidence_run.run("unused.ssp", write=True, progress=False)
    behaviour["bad"] = lambda ctx: (_ for _ in ()).throw(RuntimeError("the tool crashed"))
    result = evidence_run.run("unused.ssp", write=True, progress=False)
    record = json.loads(evidence.read_text())["records"]["b.value"]
    assert result["failed"] == ["b.value"]
    assert record["status"] == "failed" and "RuntimeError: the tool crashed" in record["error"]
    assert "value" not in record


def test_an_interrupted_run_leaves_the_committed_file_as_it_was(sandbox):
    evidence, _, behaviour = sandbox
    evidence_run.run("unused.ssp", write=True, progress=False)
    committed = evidence.read_bytes()

    def interrupted(ctx):
        raise KeyboardInterrupt
    behaviour["bad"] = interrupted
    with pytest.raises(KeyboardInterrupt):
        evidence_run.run("unused.ssp", write=True, progress=False)
    assert evidence.read_bytes() == committed
    assert sorted(p.name for p in evidence.parent.iterdir()) == ["evidence.json"]


def test_a_probe_whose_inputs_changed_is_stale(sandbox, monkeypatch):
    evidence, _, _ = sandbox
    evidence_run.run("unused.ssp", write=True, progress=False)
    probes = evidence_run.catalogue().select()
    data = store.load(evidence)
    assert evidence_run.stale_probes(probes, data) == []
    monkeypatch.setattr(evidence_run, "inputs_hash", lambda patterns: "another")
    assert [p.name for p in evidence_run.stale_probes(probes, data)] == ["good", "bad"]


def test_a_file_that_is_not_an_evidence_file_is_refused_naming_it(tmp_path):
    bad = tmp_path / "evidence.json"
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="evidence.json: not an evidence file"):
        store.load(bad)


def test_an_unknown_probe_is_one_line_and_exit_2():
    done = subprocess.run([sys.executable, "-m", "snake_cli", "evidence", "--only", "nope"],
                          capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--only 'nope': no such probe" in lines[0]
