"""The held-out obstacle study (studies/obstacle_evaluation.py): its fields drawn from the seed
alone within the stated ranges, tuning and evaluation kept apart, and its statistics on
synthetic runs whose answers are worked out by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant_fmu.snake_plant.field import SplitMix64
from studies import obstacle_evaluation as study
from studies.obstacles import JAM_SPEED, JAM_WINDOW, locomotion_metrics, run_lengths
from tests.studies.test_obstacles import H, synthetic


def test_an_evaluation_field_is_drawn_from_its_seed_alone_within_the_stated_ranges():
    fields = [study.evaluation_field(s) for s in study.EVALUATION_SEEDS]
    assert fields == [study.evaluation_field(s) for s in study.EVALUATION_SEEDS]
    for f in fields:
        assert 0.1 <= f.radius < 0.3 and 1.6 <= f.spacing < 3.0 and -math.pi <= f.heading < math.pi
    # the first draw of seed 1001, by hand: splitmix64 of 1001 + 2^32, its top 53 bits
    first = (SplitMix64(1001 + 2 ** 32).next() >> 11) / 2.0 ** 53
    assert fields[0].radius == 0.1 + 0.2 * first
    headings = np.array([f.heading for f in fields])
    assert headings.min() < -2.5 and headings.max() > 2.5        # the whole circle is drawn


def test_tuning_and_evaluation_fields_are_kept_apart():
    runs = study.study_runs()
    assert len({r.key for r in runs}) == len(runs)
    tuning = {r.field.seed for r in runs if r.fields == "tuning" and r.field}
    evaluation = {r.field.seed for r in runs if r.fields == "evaluation"}
    assert tuning == set(range(1, 21)) and evaluation == set(range(1001, 1101)) and not tuning & evaluation
    gaits = len(study.GAITS)
    assert len(runs) == gaits * (20 + len(study.LATTICES)) + gaits * 100 + 2 * 100 + 2


def test_a_field_sets_the_heading_of_every_link_its_angle_and_xi_star():
    f = study.Field(1001, 0.15, 2.5, -1.2)
    values = f.values(6, heading_loop=True)
    assert values["plant.field_angle"] == values["controller.xi_ref"] == -1.2
    assert [values[f"plant.theta_start[{i}]"] for i in range(1, 7)] == [-1.2] * 6
    assert "controller.xi_ref" not in f.values(6, heading_loop=False)       # the open-loop gait
    paper = study.Run("evaluation", "isotropic", "paper gait", f).start_values(6)
    assert "controller.xi_ref" not in paper and paper["plant.c_t"] == paper["plant.c_n"] == 1.0
    ablated = study.Run("evaluation", "isotropic", "without phase following", f).start_values(6)
    assert ablated["controller.phase_following"] == 0 and ablated["controller.omega0"] == 3.0
    assert study.Run("open", "anisotropic", "contact gait").start_values(6)["plant.field_spacing"] == 0.0


@pytest.mark.parametrize("heading", [0.0, 2.0, -2.9])
def test_the_speed_is_the_progress_along_the_heading(heading):
    """A run at 0.3 m/s along ``heading``: 0.3 along it, 0 across it, never jammed."""
    r = synthetic(lambda t: 0.3 * t * math.cos(heading))
    r["plant.w_y"] = 0.3 * r["time"] * math.sin(heading)
    m = locomotion_metrics(r, mass=6.0, heading=heading)
    assert m["mean_v"] == pytest.approx(0.3, rel=1e-9) and m["jams"] == [] and m["longest_jam"] == 0.0
    across = locomotion_metrics(r, mass=6.0, heading=heading + math.pi / 2)
    assert abs(across["mean_v"]) < 1e-12 and across["longest_jam"] == pytest.approx(50.0, abs=H)


def test_each_jam_is_measured_from_its_start_to_the_escape():
    """Stalls of 4 s and 7 s at 0.3 m/s: each is a jam of its length less two thirds of a window
    (the window holds less than 0.05 T / 0.3 = T / 6 of motion from T - T / 6 after the stall's
    start to T / 6 after its end)."""
    def x(t):
        moving = np.clip(t, 0, 20) + np.clip(t - 24, 0, 16) + np.clip(t - 47, 0, None)
        return 0.3 * moving
    m = locomotion_metrics(synthetic(x), mass=6.0)
    assert m["jams"] == pytest.approx([4.0 - 2 * JAM_WINDOW / 3, 7.0 - 2 * JAM_WINDOW / 3], abs=2 * H)
    assert JAM_SPEED == 0.05
    assert run_lengths(np.array([1, 1, 0, 1, 0, 0, 1, 1, 1], bool)) == [2, 1, 3]
    assert run_lengths(np.zeros(4, bool)) == []


def test_the_distribution_and_the_fractions_count_a_failed_run_as_missing():
    v = np.r_[np.arange(1.0, 100.0), np.nan]                 # 1..99 and one failed run
    d = study.distribution(v)
    assert d == {"median": 50.0, "p5": pytest.approx(5.9), "p95": pytest.approx(94.1), "n": 99}
    assert study.fraction(v, lambda x: x >= 50.0) == 0.5     # 50 of the 100 fields
    assert math.isnan(study.distribution(np.array([np.nan]))["median"])


def test_a_rules_paired_gain_and_its_interval_on_known_differences():
    """Differences N(0.1, 0.05^2) over 100 fields: the mean within two standard errors of 0.1,
    the 95 % interval about 2 x 1.96 x 0.005 wide around the sample mean; a pair with a failed
    run is left out."""
    rng = np.random.default_rng(4)
    ablated = rng.uniform(0.0, 0.5, 100)
    whole = ablated + rng.normal(0.1, 0.05, 100)
    whole[7] = np.nan
    g = study.paired_gain(whole, ablated)
    assert g["n"] == 99 and abs(g["gain"] - 0.1) < 2 * 0.05 / math.sqrt(99)
    assert g["low"] < g["gain"] < g["high"]
    assert (g["high"] - g["low"]) == pytest.approx(2 * 1.96 * 0.05 / math.sqrt(99), rel=0.25)


def _results(speeds: dict, jam=1.0, force=100.0) -> tuple[dict, list]:
    """Fabricated metrics of every study run: gait -> speed on every field."""
    runs = study.study_runs()
    def spread(r):                 # up to 4 mm/s, field by field and gait by gait: intervals of width
        where = r.field.seed if r.field else int(2 * r.lattice)
        return 0.001 * ((where * (list(study.GAITS).index(r.gait) + 2)) % 5)
    return {r.key: {"mean_v": speeds.get(r.gait, 0.0) + spread(r), "longest_jam": jam, "peak_force": force, "cot": 1.0,
                    "jams": [jam]} for r in runs}, runs


def test_the_summary_of_known_runs():
    speeds = {"contact gait": 0.5, "without phase following": 0.3, "without the relief reflex": 0.55,
              "without jam resolution": 0.6, "paper gait": 2.0}
    results, runs = _results(speeds)
    results[runs[-3].key]["mean_v"] = np.nan              # one evaluation run of the paper gait failed
    fig = study.summary(results, runs)
    contact = fig["gaits"]["contact gait"]
    assert contact["speed"]["median"] == pytest.approx(0.502, abs=0.002)
    assert contact["at_target"] == 1.0 and contact["jam_within"] == 1.0
    assert contact["escape"]["n"] == 100 and contact["force_within"] == 1.0
    assert fig["tuning"]["without phase following"]["gain"] == pytest.approx(0.2, abs=0.004)
    assert fig["tuning"]["without jam resolution"]["gain"] == pytest.approx(-0.1, abs=0.004)
    assert study.kept_rules(fig) == {"without phase following": True, "without the relief reflex": False,
                                     "without jam resolution": False}
    assert fig["grip"]["open"]["ratio"] == pytest.approx(0.5 / 2.0, rel=0.01)
    assert fig["grip"]["evaluation"]["ratio"] == pytest.approx(0.5 / 2.0, rel=0.01)   # the failed run left out


def test_the_study_runs_once_per_inputs_and_reads_its_runs_after(obstacle_ssp, tmp_path, monkeypatch):
    """Two 12 s runs through the batch runner; the same call again reads runs.json (a pool would
    fail), and a changed run is run again."""
    f = study.evaluation_field(1001)
    runs = [study.Run("evaluation", "isotropic", "contact gait", f), study.Run("open", "anisotropic", "paper gait")]
    first = study.run_study(obstacle_ssp, tmp_path, runs, workers=1, progress=False, stop_time=12.0)
    assert set(first) == {r.key for r in runs} and all("mean_v" in m for m in first.values())

    def no_pool(*_a, **_k):
        raise AssertionError("ran again")
    monkeypatch.setattr(study, "ProcessPoolExecutor", no_pool)
    assert study.run_study(obstacle_ssp, tmp_path, runs, workers=1, progress=False, stop_time=12.0) == first
    with pytest.raises(AssertionError, match="ran again"):
        study.run_study(obstacle_ssp, tmp_path, runs[:1], workers=1, progress=False, stop_time=12.0)


#: the docs' verdict on each target of the study (docs/obstacles.md), as a test of the
#: evidence it cites: (the row's first words, the records, whether the target is met)
TARGETS = {
    "mean speed >= 0.2 m/s in >= 95 fields": lambda r: r["obstacle_study.contact.at_target"] >= 95,
    "median >= 0.4 m/s": lambda r: r["obstacle_study.contact.v_median"] >= 0.4,
    "stretch: >= 0.3 m/s in 99 fields": lambda r: r["obstacle_study.contact.at_stretch"] >= 99,
    "longest jam <= 3 s in >= 95 fields": lambda r: r["obstacle_study.contact.jam_within"] >= 95,
    "peak force on one link <= 300 N in >= 95 fields": lambda r: r["obstacle_study.contact.force_within"] >= 95,
    "every rule kept has a benefit whose 95 % interval excludes 0": lambda r: all(
        r[f"obstacle_study.tuning.{k}.low"] > 0 for k in ("no_phase_following", "no_relief", "no_jam_resolution")),
    "the paper's ground, with and without pegs: >= 90 % of the paper gait's speed": lambda r: min(
        r["obstacle_study.grip.evaluation.ratio"], r["obstacle_study.grip.open.ratio"]) >= 0.9,
}


def test_the_docs_verdict_on_each_target_is_the_evidences():
    """docs/obstacles.md says "yes" or "no" per target: what docs/evidence.json's records say."""
    import json
    import re

    from studies.evidence.store import EVIDENCE, ROOT
    records = {k: v["value"] for k, v in json.loads(EVIDENCE.read_text())["records"].items() if "value" in v}
    rows = re.findall(r"^\| ([^|]+?) \| .* \| (yes|no) \|$", (ROOT / "docs" / "obstacles.md").read_text(), re.M)
    said = {first: verdict == "yes" for first, verdict in rows}
    assert set(said) == set(TARGETS)
    for target, met in TARGETS.items():
        assert said[target] == met(records), target


def test_the_docs_statement_on_the_contacts_convergence_is_the_evidences():
    """docs/obstacles.md: the first impact's peak agrees within 0.1 N as the step is refined,
    and grows as the contact is stiffened (the 8 times stiffer contact's at least twice the
    set's: sqrt 8 = 2.8 for an impact)."""
    import json

    from studies.evidence.store import EVIDENCE
    r = {k: v.get("value") for k, v in json.loads(EVIDENCE.read_text())["records"].items()}
    first = {key: r[f"contact_convergence.{key}.first_peak"] for key in ("set", "step_half", "step_quarter", "k_2",
                                                                         "k_4", "k_8")}
    assert max(first["set"], first["step_half"], first["step_quarter"]) - \
        min(first["set"], first["step_half"], first["step_quarter"]) < 0.1
    assert first["set"] < first["k_2"] < first["k_4"] < first["k_8"] and first["k_8"] >= 2 * first["set"]
