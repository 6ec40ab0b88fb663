"""The master knows no snake: what spans the snake's FMUs reaches it through the rules its
packages register (cosim.rules), and a system of other FMUs gets none of them."""
from __future__ import annotations

import types
import warnings

import numpy as np
import pytest

from cosim import rules
from cosim.master import simulate
from cosim.notices import SimulationWarning, StabilityWarning
from snake_system.rules import RULES


def test_the_snakes_rules_are_found_through_their_entry_point():
    """pyproject.toml declares them under cosim.run_rules; cosim imports no snake package."""
    assert RULES in rules.installed()


def _system(*sources):
    return types.SimpleNamespace(components={f"c{k}": types.SimpleNamespace(source=s) for k, s in enumerate(sources)})


@pytest.mark.parametrize("sources, applies", [
    (("resources/SnakePlant.fmu",), True),
    (("resources/Other.fmu", "resources/SnakeController.fmu"), True),
    (("resources/BouncingBall.fmu", "resources/Dahlquist.fmu"), False),
    ((), False),
])
def test_the_snakes_rules_apply_to_systems_that_hold_one_of_its_fmus(sources, applies):
    assert RULES.applies(_system(*sources)) is applies
    assert (RULES in rules.rules_of(_system(*sources))) is applies


class _Refusing:
    """Rules of a made-up package: refuse every run, warn once, record one value."""
    input_uses: dict = {}

    def applies(self, system):
        return True

    def refuse(self, run):
        if run.step > 0.05:
            raise ValueError(f"step_size={run.step!r} is too long for this model")

    def warnings(self, run):
        return [(StabilityWarning, "a registered rule warns")]

    def meta(self, run):
        return {"registered": run.step}

    def draws(self, result):
        return False

    def plot(self, result, path, title="", **references):
        raise AssertionError("never asked: draws is False")


@pytest.fixture
def registered():
    extra = _Refusing()
    rules.register(extra)
    rules.register(extra)                      # once, however often registered
    assert rules._registered.count(extra) == 1
    yield extra
    rules._registered.remove(extra)


def test_a_registered_rule_refuses_warns_and_records_through_the_master(ssp_path, registered):
    with pytest.raises(ValueError, match="step_size=0.1 is too long"):
        simulate(ssp_path, "closed_loop", step_size=0.1, stop_time=0.2, reuse=False)
    with pytest.warns(StabilityWarning, match="a registered rule warns"):
        result = simulate(ssp_path, "closed_loop", stop_time=0.05, reuse=False)
    assert result.meta["registered"] == 0.01
    assert "a registered rule warns" in result.meta["warnings"]
    assert len(result.meta["link_half_lengths"]) == 6     # the snake's rules still apply


def test_the_snakes_rules_refuse_and_warn_as_before(ssp_path):
    """The adaptive budget refuses (ValueError naming plant.max_step), the joint loop's bound
    warns (h B K_d >= 2), and neither is said where the run is within them."""
    with pytest.raises(ValueError, match="max_step"):
        simulate(ssp_path, "closed_loop", start_values={"plant.integrator": 1, "plant.max_step": 1e-9},
                 stop_time=0.02, reuse=False)
    with pytest.warns(StabilityWarning, match="h B K_d"):
        simulate(ssp_path, "closed_loop", step_size=0.05, stop_time=0.1, reuse=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SimulationWarning)
        simulate(ssp_path, "closed_loop", stop_time=0.05, reuse=False)


def test_a_result_no_installed_package_draws_is_refused_naming_its_columns(tmp_path):
    result = np.zeros(3, dtype=[("time", float), ("ball.h", float)])
    with pytest.raises(ValueError, match=r"no installed package draws .*'ball.h'"):
        rules.plotter_of(result)
