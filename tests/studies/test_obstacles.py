"""The obstacle-aided study (studies/obstacles.py): its metrics on synthetic runs whose answers
are worked out by hand, its verdict on the targets, and the report section."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from cosim.results import described
from studies import obstacles
from studies.obstacles import JAM_SPEED, JAM_WINDOW, locomotion_metrics

H = 0.01


def synthetic(x, contact_n=None, power=None, n=6):
    """A run of 60 s sampled every H with the centre at (x(t), 0) and given contact forces."""
    t = np.round(np.arange(0.0, 60.0 + H / 2, H), 10)
    names = ["time", "plant.w_x", "plant.w_y", "plant.power"] + [
        f"plant.contact_force_{d}[{i}]" for d in "tn" for i in range(1, n + 1)] + [
        f"plant.theta[{i}]" for i in range(1, n + 1)]
    r = np.zeros(len(t), dtype=[(name, "f8") for name in names])
    r["time"], r["plant.w_x"] = t, x(t)
    r["plant.power"] = 1.0 if power is None else power(t)
    if contact_n is not None:
        r["plant.contact_force_n[2]"] = contact_n(t)
    return described(r, None)


def test_a_steady_run_is_never_jammed_and_its_speed_and_cost_are_exact():
    r = synthetic(lambda t: 0.3 * t)
    m = locomotion_metrics(r, mass=6.0)
    assert m["mean_v"] == pytest.approx(0.3, rel=1e-12)
    assert m["jammed"] == 0.0 and m["longest_jam"] == 0.0
    # 1 W over 50 s against 6 kg g 15 m
    assert m["cot"] == pytest.approx(50.0 / (6.0 * 9.81 * 15.0), rel=1e-3)


def test_a_stall_is_a_jam_for_its_length_less_two_thirds_of_a_window():
    """At 0.3 m/s, stalled from 20 s to 26 s: a window of T ending at t is jammed while it holds
    less than 0.05 T / 0.3 = T / 6 of motion, so from 20 + T - T/6 to 26 + T/6: 6 - 2T/3 s."""
    stall = lambda t: np.where(t < 20, 0.3 * t, np.where(t < 26, 6.0, 6.0 + 0.3 * (t - 26)))
    m = locomotion_metrics(synthetic(stall), mass=6.0)
    expected = 6.0 - 2.0 * JAM_WINDOW / 3.0
    assert m["longest_jam"] == pytest.approx(expected, abs=2 * H)
    assert m["jammed"] == pytest.approx(expected / 50.0, abs=3 * H / 50.0)
    assert m["mean_v"] == pytest.approx((6.0 + 0.3 * 34.0 - 0.3 * 10.0) / 50.0, rel=1e-9)   # x(60) - x(10)
    assert pytest.approx(0.3 * JAM_WINDOW / 6.0) == JAM_SPEED * JAM_WINDOW        # the T / 6 above


def test_the_peak_force_is_the_largest_on_one_link_after_the_start():
    """|F| of the forces of one link; a larger force before t = 10 s does not count."""
    force = lambda t: np.where(t < 10, -500.0, -40.0 * np.sin(t) ** 2)
    m = locomotion_metrics(synthetic(lambda t: 0.1 * t, contact_n=force), mass=6.0)
    t = np.arange(10.0, 60.0 + H / 2, H)
    assert m["peak_force"] == pytest.approx(np.max(40.0 * np.sin(t) ** 2), rel=1e-12)


def row(case, gait, v, jam=0.0, peak=100.0, kind="field", value=1.0):
    return {"ground": "isotropic", "case": case, "kind": kind, "value": value, "gait": gait,
            "mean_v": v, "jammed": 0.0, "longest_jam": jam, "peak_force": peak, "cot": 1.0}


def test_the_targets_say_what_was_met_and_where_not():
    table = [row("seed 1", "paper gait", 0.0, peak=100.0), row("seed 1", "contact gait", 0.35, peak=150.0),
             row("seed 2", "paper gait", 0.0, peak=100.0), row("seed 2", "contact gait", 0.15, jam=6.0, peak=250.0),
             row("lattice 2 m", "paper gait", 0.0, kind="lattice", value=2.0),
             row("lattice 2 m", "contact gait", 0.4, kind="lattice", value=2.0),
             row("lattice 3 m", "paper gait", 0.0, kind="lattice", value=3.0),
             row("lattice 3 m", "contact gait", 0.0, kind="lattice", value=3.0)]   # not a target
    speed, jam, force = obstacles.targets(table)
    assert speed.startswith("- speed") and "not met" in speed and "seed 2" in speed
    assert "lowest 0.150" in speed and "best 0.400" in speed and "2 of 3 at the 0.3" in speed
    assert "not met" in jam and "seed 2 (6.0 s)" in jam
    assert "not met" in force and "seed 2 (250 N against 100 N)" in force and "2 of 3" in force


@pytest.mark.slow
def test_the_report_section_writes_its_figures_and_its_table_from_the_runs(obstacle_ssp, tmp_path):
    """One field and one lattice on both grounds, 12 s (the metrics start at 10 s): the files, and every number of the
    table recomputed here from runs of the same variants."""
    (tmp_path / "data").mkdir()
    files, text = obstacles.obstacle_section(obstacle_ssp, tmp_path, frames=4, seeds=(1,), lattices=(2.0,),
                                             stop_time=12.0)
    for name in ("obstacle_bodies.png", "obstacle_speeds.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from tests.helpers import page_data
    assert "(obstacles.html)" in text
    page = page_data(tmp_path / "obstacles.html")        # both gaits, in the field the plant made
    assert [run["label"] for run in page["runs"]] == ["contact gait", "paper gait"]
    for run in page["runs"]:
        assert run["scene"]["pegs"] == [list(peg) for peg in obstacles.field_pegs(obstacle_ssp, 1)]
    from PIL import Image
    with Image.open(tmp_path / "obstacles.gif") as gif:
        assert gif.n_frames == 4
    with open(tmp_path / "data" / "obstacles.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8                       # 2 grounds x 2 cases x 2 gaits
    from cosim.master import simulate
    case = obstacles.Case("isotropic", "lattice", 2.0)
    from cosim.system import as_system
    values = as_system(obstacle_ssp).resolve(case.values())        # plant.c_t: every link, as -v
    r = simulate(obstacle_ssp, "obstacle_aided", start_values=values, stop_time=12.0)
    mine = locomotion_metrics(r, mass=6.0)
    theirs = next(x for x in rows if x["ground"] == "isotropic" and x["case"] == case.label
                  and x["gait"] == "contact gait")
    for key in ("mean_v", "peak_force", "longest_jam"):
        assert float(theirs[key]) == pytest.approx(mine[key], rel=1e-5, abs=1e-9)
    assert f"{mine['mean_v']:+.3f}" in text and "Targets" in text
