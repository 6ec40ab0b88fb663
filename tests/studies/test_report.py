"""``python -m ssp report`` writes every listed file; the figures' data are the runs' data."""
from __future__ import annotations

import numpy as np
import pytest

from cosim import metrics
from cosim.results import read_csv
from studies.report import build_report

pytestmark = pytest.mark.slow

FIGURES = ["fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig12", "fig13", "fig14", "fig15"]


@pytest.fixture(scope="module")
def report(ssp_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    build_report(ssp_path, out, frames=8, variants=False, beyond=False)   # beyond: its own test below
    return out


def test_every_file_is_written(report):
    for name in FIGURES:
        png = report / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert (report / "data" / f"{name if name != 'fig07' else 'fig07_segments'}.csv").exists()
    from PIL import Image
    with Image.open(report / "snake.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames == 8
    text = (report / "index.md").read_text()
    for name in FIGURES:
        assert f"({name}.png)" in text
    for scenario in ("straight_gait", "turning_gait", "closed_loop"):
        assert (report / "data" / f"{scenario}.csv").exists()
        assert (report / "data" / f"{scenario}.meta.json").exists()


def test_the_report_links_a_viewer_of_its_closed_loop(report):
    from tests.helpers import page_data
    assert "(closed_loop.html)" in (report / "index.md").read_text()
    data = page_data(report / "closed_loop.html")
    closed = read_csv(report / "data" / "closed_loop.csv")
    assert [run["label"] for run in data["runs"]] == ["closed loop"]
    assert data["runs"][0]["scene"]["half_lengths"] == closed.link_half_lengths.tolist()


def test_figure_data_are_the_run_data(report):
    closed = read_csv(report / "data" / "closed_loop.csv")
    fig12 = read_csv(report / "data" / "fig12.csv")
    np.testing.assert_array_equal(fig12["time"], closed["time"])
    np.testing.assert_array_equal(fig12["v"], closed["plant.v"])
    np.testing.assert_array_equal(fig12["v_average"][np.isfinite(fig12["v_average"])],
                                  metrics.phase_average(closed["time"], closed["plant.v"],
                                                        closed["controller.omega"])[np.isfinite(fig12["v_average"])])
    fig14 = read_csv(report / "data" / "fig14.csv")
    for i in range(1, 6):
        np.testing.assert_array_equal(fig14[f"phi[{i}]"], closed[f"plant.phi[{i}]"])
        np.testing.assert_array_equal(fig14[f"phi_ref[{i}]"], closed[f"controller.phi_ref[{i}]"])
    for fig, run in (("fig08", "straight_gait"), ("fig09", "turning_gait"), ("fig15", "closed_loop")):
        data, r = read_csv(report / "data" / f"{fig}.csv"), read_csv(report / "data" / f"{run}.csv")
        np.testing.assert_array_equal(data["w_x"], r["plant.w_x"])
        np.testing.assert_array_equal(data["w_y"], r["plant.w_y"])


def test_metrics_in_the_report_are_computed_from_the_runs(report):
    closed = read_csv(report / "data" / "closed_loop.csv")
    avg = metrics.phase_average(closed["time"], closed["plant.v"], closed["controller.omega"])
    final, _, _ = metrics.step_metrics(closed["time"], avg, y0=0.0)
    assert f"{final:.3f} m/s" in (report / "index.md").read_text()
    turning = read_csv(report / "data" / "turning_gait.csv")
    sel = turning["time"] >= 5.0
    _, _, R, _ = metrics.fit_circle(turning["plant.w_x"][sel], turning["plant.w_y"][sel])
    assert f"R = {R:.2f} m" in (report / "index.md").read_text()


def test_beyond_the_paper_section(ssp_path, tmp_path):
    """The ground scenarios' figures and table; the numbers are recomputed from the runs."""
    from studies.beyond import beyond_the_paper, late_mean
    (tmp_path / "data").mkdir()
    files, text = beyond_the_paper(ssp_path, tmp_path, frames=4, spacings=(2.5, 6.0))
    for name in ("beyond_patch.png", "beyond_pegs.png", "beyond_spacing.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    with Image.open(tmp_path / "pegs.gif") as gif:
        assert gif.n_frames == 4
    coulomb = read_csv(tmp_path / "data" / "coulomb_gait.csv")
    assert f"mean v {late_mean(coulomb, 'plant.v', 10):.3f} m/s" in text
    header, *rows = (tmp_path / "data" / "peg_spacing.csv").read_text().splitlines()
    assert header == "spacing,mean_v" and [float(r.split(",")[0]) for r in rows] == [2.5, 6.0]
    assert "| 6 | +0.0000 | 0 |" in text or "| 6 | -0.0000 | 0 |" in text    # out of reach: no motion
