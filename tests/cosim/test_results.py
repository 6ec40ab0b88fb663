"""A run's result knows what it is: values, names, units, parameter set,
archive, link lengths; it writes, reads back and plots itself and gives its figures of merit,
each computed in cosim/metrics.py."""
from __future__ import annotations

import numpy as np
import pytest

from cosim import metrics
from cosim.master import simulate
from cosim.results import SimulationResult, read_csv


@pytest.fixture(scope="module")
def result(ssp_path):
    return simulate(ssp_path, "closed_loop", {"plant.m[3]": 2.0}, stop_time=4.0)


def test_the_result_carries_its_description(result, ssp_path):
    assert isinstance(result, SimulationResult) and result.names[0] == "time"
    assert result.parameter_set == "closed_loop" and result.archive == str(ssp_path)
    assert result.units["plant.v"] == "m/s" and result.units["time"] == "s"
    assert result.start_values == {"plant.m[3]": 2.0} and result.step_size == 0.01
    assert result.link_half_lengths.tolist() == [1.0] * 6 and result.meta["mass"] == 7.0
    column = result["plant.v"]
    assert type(column) is np.ndarray and column.shape == (len(result),)
    assert isinstance(result[:10], SimulationResult) and result[:10].parameter_set == "closed_loop"


def test_it_writes_and_reads_itself_back(result, tmp_path):
    path = result.to_csv(tmp_path / "r.csv")
    back = read_csv(path)
    assert back.names == result.names and back.units == result.units
    assert back.link_half_lengths.tolist() == result.link_half_lengths.tolist()
    for name in result.names:
        np.testing.assert_array_equal(back[name], result[name])       # %.17g: exact round trip


def test_its_figures_of_merit_are_the_metrics_modules(result):
    t = result["time"]
    assert result.mean_of("plant.v", last=1.0) == metrics.mean_over(t, result["plant.v"], last=1.0)
    assert result.mean_of("plant.v", last=1.0) == pytest.approx(np.mean(result["plant.v"][t >= 3.0 - 1e-9]))
    cot, work, distance = metrics.cost_of_transport(t, result["plant.power"], result["plant.w_x"],
                                                    result["plant.w_y"], mass=7.0, t_from=2.0)
    assert result.cost_of_transport(since=2.0) == cot and cot == work / (7.0 * metrics.G * distance)
    assert result.final("plant.w_x") == result["plant.w_x"][-1]


def test_it_plots_itself(result, tmp_path):
    png = result.plot(tmp_path / "r.png", title="closed loop", v_ref=1.0, xi_ref=np.pi / 4)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
