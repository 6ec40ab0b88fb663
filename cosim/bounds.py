"""Bounds of a run that no single FMU can check, because they span FMUs or need the
communication step: checked by :func:`cosim.master.simulate` (so by ``run`` and ``sweep``)
before the first step. A bound one FMU can compute from its own values is that FMU's (the
plant's RK4 bounds: plant_fmu/snake_plant/stability.py).

* :func:`check_budgets` refuses what cannot finish: the plant's adaptive integrator may take
  at most MAX_ADAPTIVE_STEPS steps per communication step, so h / max_step above it (the
  plant refuses the same at its first doStep).
* :func:`stability_warnings` warns past a bound of the sampled loop: the inner joint loop
  u = K_p (phi_ref - phi) - K_d phi_dot, held over h, acts on phi_ddot = B u with
  B = lambda_max(D F(0)^-1 D^T) (the snake's joint inertia at the straight posture, eq. (5)):
  its fast mode phi_dot_{k+1} = (1 - h B K_d) phi_dot_k is stable only for h B K_d < 2
  (forward-Euler bound of the zero-order hold).
* :func:`connection_warnings` warns where the run's settings make an FMU read an input the
  archive leaves unconnected (the FMU's input-use table, ``FmuSpec.input_uses``: an FMU cannot
  see its connections), e.g. the contact gait's contact forces.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .run import Run

#: the sampled joint loop's bound h B K_d < JOINT_LOOP_BOUND
JOINT_LOOP_BOUND = 2.0


def run_value(run: Run, name: str, default: float | None = None) -> float | None:
    """``component.variable`` as the run sets it (SystemInfo.value_of)."""
    return run.system.value_of(run.parameter_set, _values(run), name, default)


def _readable(run: Run) -> bool:
    """Whether the archive's FMUs can be read (else loading them says why, naming the FMU)."""
    try:
        return run.system.variables is not None
    except Exception:
        return False


def check_budgets(run: Run) -> None:
    """ValueError naming plant.max_step where the adaptive integrator could not finish one
    communication step within its budget."""
    if "plant" not in run.system.components or run_value(run, "plant.integrator") != 1.0:
        return
    from plant_fmu.snake_plant.messages import say
    from plant_fmu.snake_plant.model import MAX_ADAPTIVE_STEPS
    max_step = run_value(run, "plant.max_step")
    if max_step is not None and max_step > 0 and not run.step / max_step <= MAX_ADAPTIVE_STEPS:
        raise ValueError(say("adaptive_budget", h=run.step, max_step=max_step,
                             steps=run.step / max_step, limit=MAX_ADAPTIVE_STEPS,
                             needed=run.step / MAX_ADAPTIVE_STEPS))


def joint_gain(run: Run) -> float | None:
    """B = lambda_max(D F(0)^-1 D^T) of the run's snake, 1 / (kg m^2) (None without a snake)."""
    from .metrics import link_count, snake_parameters
    if "plant" not in run.system.components or link_count(run.system) < 2:
        return None
    try:
        params = snake_parameters(run.system, run.parameter_set, _values(run))
        return _joint_gain(tuple(params.m.tolist()), tuple(params.l.tolist()))
    except ValueError:                # the plant names the bad value itself
        return None


@functools.lru_cache(maxsize=256)
def _joint_gain(m: tuple, l: tuple) -> float:
    """lambda_max(D F(0)^-1 D^T) of links of masses ``m`` and half lengths ``l`` (once per
    snake: a sweep's variants share it)."""
    from plant_fmu.snake_plant.model import SnakeModel, SnakeParameters
    n = len(m)
    model = SnakeModel(SnakeParameters(
        m=np.array(m), l=np.array(l), c_t=np.full(n, SnakeParameters.DEFAULTS["c_t"]),
        c_n=np.full(n, SnakeParameters.DEFAULTS["c_n"])))
    mass = model.mass_matrix(np.zeros(n))
    return float(np.linalg.eigvalsh(model.D @ np.linalg.solve(mass, model.D.T)).max())


def stability_warnings(run: Run) -> list[str]:
    """The texts of the bounds the run is past (none where it is within them)."""
    if "controller" not in run.system.components or not _readable(run):
        return []
    kd = run_value(run, "controller.Kd_phi")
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


def connection_warnings(run: Run) -> list[str]:
    """One text per input-use rule that holds under the run's values while the archive leaves
    some of its inputs unconnected (each rule names its inputs and what the FMU does then)."""
    from ssp.wiring import SPECS
    if not _readable(run):
        return []
    fed = {(end, connector) for _, _, end, connector in run.system.connections}
    said = []
    for comp, info in run.system.components.items():
        spec = SPECS.get(Path(info.source).stem)
        for rule in () if spec is None else spec.input_uses:
            if not rule.applies(lambda name, default, comp=comp: run_value(run, f"{comp}.{name}", default)):
                continue
            loose = [name for name in run.system.variables.get(comp, {})
                     if name.partition("[")[0] in rule.inputs and (comp, name) not in fed]
            if loose:
                said.append(f"{comp}.{_listed(loose)} {'is' if len(loose) == 1 else 'are'} not "
                            f"connected, but {rule.condition} reads {'it' if len(loose) == 1 else 'them'}: "
                            f"{rule.otherwise}")
    return said


def _listed(names: list[str]) -> str:
    """The names by row, consecutive indices as a range: ``a[1..6], b[1..6]``."""
    rows: dict[str, list[str]] = {}
    for name in names:
        rows.setdefault(name.partition("[")[0], []).append(name)
    return ", ".join(_range(row, found) for row, found in rows.items())


def _range(row: str, names: list[str]) -> str:
    index = [int(n.partition("[")[2].rstrip("]")) for n in names if "[" in n]
    if len(index) < 2 or len(index) != len(names) or index != list(range(index[0], index[-1] + 1)):
        return ", ".join(names)
    return f"{row}[{index[0]}..{index[-1]}]"


def _values(run: Run) -> dict:
    return {f"{comp}.{name}": value for comp, values in run.overrides.items()
            for name, value in values.items()}
