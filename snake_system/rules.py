"""The snake's run rules (a :class:`cosim.rules.RunRules`, registered in pyproject.toml under
the entry-point group ``cosim.run_rules``), checked by the master before the first step:

* :meth:`SnakeRules.refuse` refuses what cannot finish: the plant's adaptive integrator may take
  at most MAX_ADAPTIVE_STEPS steps per communication step, so h / max_step above it (the plant
  refuses the same at its first doStep).
* :meth:`SnakeRules.warnings` warns past a bound of the sampled loop: the inner joint loop
  u = K_p (phi_ref - phi) - K_d phi_dot, held over h, acts on phi_ddot = B u with
  B = lambda_max(D F(0)^-1 D^T) (the snake's joint inertia at the straight posture, eq. (5)):
  its fast mode phi_dot_{k+1} = (1 - h B K_d) phi_dot_k is stable only for h B K_d < 2
  (forward-Euler bound of the zero-order hold).
* ``input_uses``: the FMUs' input-use tables (``FmuSpec.input_uses``), e.g. the contact gait
  reads the contact forces: the master warns where the archive leaves them unconnected.
* :meth:`SnakeRules.meta`: the snake's link half lengths and mass, in the result's metadata;
  :meth:`SnakeRules.plot`: a result's four panels (snake_system.plots); :meth:`SnakeRules.view`:
  its page in the viewer (snake_system.viewer).
"""
from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from cosim.notices import StabilityWarning
from cosim.rules import Said, readable
from cosim.run import Run
from cosim.system import SystemInfo
from plant_fmu.snake_plant.messages import say
from plant_fmu.snake_plant.model import MAX_ADAPTIVE_STEPS, SnakeModel, SnakeParameters
from ssp.wiring import SPECS

from .body import body_meta, has_snake, links_in_result, snake_parameters
from .plots import plot_closed_loop
from .viewer import Page, page

#: the sampled joint loop's bound h B K_d < JOINT_LOOP_BOUND
JOINT_LOOP_BOUND = 2.0


class SnakeRules:
    """The rules of systems made of the snake's FMUs."""

    input_uses = {identifier: spec.input_uses for identifier, spec in SPECS.items()}

    def applies(self, system: SystemInfo) -> bool:
        """Whether the system holds one of the snake's FMUs (ssp.wiring.SPECS)."""
        return any(Path(info.source).stem in SPECS for info in system.components.values())

    def refuse(self, run: Run) -> None:
        """ValueError where the adaptive integrator cannot finish a step (check_budgets)."""
        check_budgets(run)

    def warnings(self, run: Run) -> list[Said]:
        """The sampled joint loop's bound, where the run is past it."""
        return [(StabilityWarning, text) for text in stability_warnings(run)]

    def meta(self, run: Run) -> dict:
        """The snake's link half lengths and mass."""
        return body_meta(run.system, run.parameter_set, run.given_values())

    def draws(self, result: Any) -> bool:
        """Whether the result has the plant's link, speed, heading and position columns."""
        return links_in_result(result) >= 1 and {"plant.v", "plant.xi", "plant.w_x"} <= set(result.dtype.names)

    def plot(self, result: Any, path: str | os.PathLike, title: str = "", **references: Any) -> Path:
        """The four panels of snake_system.plots.plot_closed_loop."""
        return plot_closed_loop(result, path, title=title, **references)

    def view(self, result: Any, compare: Any = None) -> Page:
        """The viewer's page of the result (snake_system.viewer), ``compare`` overlaid."""
        runs = [(result, "run")] + ([(compare, "compared run")] if compare is not None else [])
        return Page(page(runs, "snake-cosim view")[0])


RULES = SnakeRules()


def check_budgets(run: Run) -> None:
    """ValueError naming plant.max_step where the adaptive integrator could not finish one
    communication step within its budget."""
    if "plant" not in run.system.components or run.value("plant.integrator") != 1.0:
        return
    max_step = run.value("plant.max_step")
    if max_step is not None and max_step > 0 and not run.step / max_step <= MAX_ADAPTIVE_STEPS:
        raise ValueError(say("adaptive_budget", h=run.step, max_step=max_step,
                             steps=run.step / max_step, limit=MAX_ADAPTIVE_STEPS,
                             needed=run.step / MAX_ADAPTIVE_STEPS))


def joint_gain(run: Run) -> float | None:
    """B = lambda_max(D F(0)^-1 D^T) of the run's snake, 1 / (kg m^2) (None without a snake)."""
    if not has_snake(run.system):
        return None
    try:
        params = snake_parameters(run.system, run.parameter_set, run.given_values())
        return _joint_gain(tuple(params.m.tolist()), tuple(params.l.tolist()))
    except ValueError:                # the plant names the bad value itself
        return None


@functools.lru_cache(maxsize=256)
def _joint_gain(m: tuple, l: tuple) -> float:
    """lambda_max(D F(0)^-1 D^T) of links of masses ``m`` and half lengths ``l`` (once per
    snake: a sweep's variants share it)."""
    n = len(m)
    model = SnakeModel(SnakeParameters(
        m=np.array(m), l=np.array(l), c_t=np.full(n, SnakeParameters.DEFAULTS["c_t"]),
        c_n=np.full(n, SnakeParameters.DEFAULTS["c_n"])))
    mass = model.mass_matrix(np.zeros(n))
    return float(np.linalg.eigvalsh(model.D @ np.linalg.solve(mass, model.D.T)).max())


def stability_warnings(run: Run) -> list[str]:
    """The texts of the bounds the run is past (none where it is within them)."""
    if "controller" not in run.system.components or not readable(run):
        return []
    kd = run.value("controller.Kd_phi")
    b = joint_gain(run)
    if kd is None or b is None or not np.isfinite(kd) or kd <= 0:
        return []
    product = run.step * b * kd
    if product < JOINT_LOOP_BOUND:
        return []
    return [f"step_size={run.step!r} makes the sampled joint loop unstable: h B K_d = {product:.3g} "
            f">= {JOINT_LOOP_BOUND:g} (B = {b:.4g} 1/(kg m^2) of the snake's joint inertia, "
            f"controller.Kd_phi={kd!r}); the torques grow without bound: use --step below "
            f"{JOINT_LOOP_BOUND / (b * kd):.3g} s or a smaller Kd_phi"]
