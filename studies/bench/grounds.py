"""The plant's costs: the numpy model and the compiled kernel per step and per right-hand side,
the ground laws, the scaling in n, each ground with each integrator.
"""
from __future__ import annotations

import atexit
import functools
import json
import shutil
import tempfile
import timeit
from pathlib import Path

import numpy as np

from experiments.sets import COULOMB_MAX_STEP, PEG_LATTICE, PEG_MAX_STEP
from ssp import wiring

from .common import light_build, per_call_us, repeat, stats
from .routes import master_run


def model_costs(n_links=6, repeats=5):
    """Right-hand side [us per evaluation] and one RK4 step [us], mid-gait state."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    model = SnakeModel(SnakeParameters.uniform(n_links))
    rng = np.random.default_rng(1)
    q = model.initial_state(theta=0.4 * np.sin(np.arange(n_links)), theta_dot=rng.normal(size=n_links),
                            w_dot=(0.8, 0.3))
    u = rng.normal(size=n_links - 1)
    number = 2000
    rhs = [1e6 * t / number for t in timeit.repeat(lambda: model.rhs(q, u), number=number, repeat=repeats)]
    step = [1e6 * t / number for t in timeit.repeat(lambda: model.step(q, u, wiring.STEP_SIZE),
                                                    number=number, repeat=repeats)]
    return {"rhs_us": stats(rhs), "rk4_step_us": stats(step)}


#: the "before" of the default right-hand side: the numpy model of commit 907302e (before the
#: ground laws), measured once and recorded with its machine and date
BEFORE_GROUND = Path(__file__).resolve().parents[1] / "data" / "rhs_before_ground.json"


def ground_costs(links=(6, 24), repeats=5):
    """Plant right-hand side and one RK4 step [us] for each ground feature, and per
    communication step with the sub-steps each scenario's max_step needs; plus the paper's
    default against the recorded model before the ground laws (BEFORE_GROUND)."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    from plant_fmu.snake_plant.ground import GroundContact, GroundSettings, Patch, lattice
    pegs = lattice(*(PEG_LATTICE[f"plant.lattice_{k}"]
                     for k in ("spacing", "x_min", "x_max", "y_min", "y_max", "r")))
    patches = tuple(Patch(4.0 * k, 4.0 * k + 3, -5, 5, 0.3, 5.0, 0.1, 0.5) for k in range(4))
    features = {  # name -> (ground law, sub-steps per 10 ms communication step)
        "paper: viscous (default)": (None, 1),
        "viscous through the general law": (lambda p: GroundContact(p, GroundSettings()), 1),
        "coulomb": (GroundSettings(law="coulomb", mu_t=0.1, mu_n=0.5).law_class(),
                    round(wiring.STEP_SIZE / COULOMB_MAX_STEP)),
        "viscous+coulomb": (GroundSettings(law="viscous+coulomb", mu_t=0.1, mu_n=0.5).law_class(),
                            round(wiring.STEP_SIZE / COULOMB_MAX_STEP)),
        "4 patches": (GroundSettings(patches=patches).law_class(), 1),
        f"peg field ({len(pegs)} pegs)": (GroundSettings(pegs=tuple(pegs)).law_class(),
                                          round(wiring.STEP_SIZE / PEG_MAX_STEP)),
    }
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import kernel, variables
    lib = kernel_library()
    rows = {}
    for n in links:
        params = SnakeParameters.uniform(n)
        rng = np.random.default_rng(1)
        q0 = SnakeModel(params).initial_state(theta=0.4 * np.sin(np.arange(n)),
                                              theta_dot=rng.normal(size=n), w_dot=(0.8, 0.3))
        u = rng.normal(size=n - 1)
        for name, (ground, substeps) in features.items():
            model = SnakeModel(params) if ground is None else SnakeModel(params, ground=ground)
            rhs = per_call_us(lambda m=model, q=q0, u=u: m.rhs(q, u), repeats)
            step = per_call_us(lambda m=model, q=q0, u=u: m.step(q, u, 1e-3), repeats)
            row = {"rhs_us": rhs, "rk4_step_us": step, "substeps": substeps,
                   "per_comm_step_us": step["median"] * substeps}
            if lib is not None:
                out_layout = layout(variables.TABLE, variables.sizes(n), "output")
                plant = kernel.CompiledPlant(lib, model, out_layout, u)
                row["kernel_step_us"] = per_call_us(lambda p=plant, q=q0, u=u: p.step(q, u, 1e-3),
                                                     repeats, 5000)
                row["kernel_per_comm_step_us"] = row["kernel_step_us"]["median"] * substeps
            rows[f"{name}, n = {n}"] = row
    return {"features": rows, "before": _before_after(repeats)}


def _before_after(repeats):
    """RHS of the default model now (n = 6, the recorded state) against the recorded figure of
    the model before the ground laws (BEFORE_GROUND: another run, on the machine it names)."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    recorded = json.loads(BEFORE_GROUND.read_text())
    rng = np.random.default_rng(2)
    q = SnakeModel(SnakeParameters.uniform(6)).initial_state(theta=rng.normal(size=6),
                                                             theta_dot=rng.normal(size=6))
    u = rng.normal(size=5)
    model = SnakeModel(SnakeParameters.uniform(6))
    now = stats([1e6 * timeit.timeit(lambda: model.rhs(q, u), number=500) / 500
                  for _ in range(3 * repeats)])
    before = recorded["rhs_before_us"]
    return {"commit": recorded["commit"], "recorded": recorded["recorded"]["date"],
            "rhs_now_us": now, "rhs_before_us": before, "ratio": now["median"] / before["median"]}


def kernel_model_costs(n_links, repeats=3, substeps=10):
    """One RK4 step [us] of the compiled kernel (called in-process), from ``substeps`` steps per
    call as the FMU's doStep makes them, so that the cost of the ctypes call is spread; and per
    right-hand side, a quarter of that."""
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters, kernel, variables
    lib = kernel_library()
    if lib is None:
        return None
    model = SnakeModel(SnakeParameters.uniform(n_links))
    rng = np.random.default_rng(1)
    q = model.initial_state(theta=0.4 * np.sin(np.arange(n_links)),
                            theta_dot=rng.normal(size=n_links), w_dot=(0.8, 0.3))
    u = rng.normal(size=n_links - 1)
    plant = kernel.CompiledPlant(lib, model, layout(variables.TABLE, variables.sizes(n_links),
                                                    "output"), u)
    calls = per_call_us(lambda: plant.step(q, u, wiring.STEP_SIZE, substeps), repeats, 1000)
    return {"rk4_step_us": stats([x / substeps for x in calls["samples"]]),
            "rhs_us": stats([x / (4 * substeps) for x in calls["samples"]])}


@functools.lru_cache(maxsize=1)
def kernel_library():
    """The plant's kernel compiled once for this process (None without a C compiler), for the
    in-process kernel costs; its folder goes at exit."""
    from fmu_framework.compiler import NativeBuildError
    from plant_fmu import spec
    from plant_fmu.snake_plant import kernel
    folder = tempfile.mkdtemp(prefix="snake_bench_kernel_")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    try:
        spec.compile_kernel(folder)
    except NativeBuildError:
        return None
    return kernel.load_kernel(folder)[0]


def scaling(links=(6, 12, 24, 48), repeats=3):
    """Real-time factor and cost per step through the master (the native pair, as the archives
    carry it), and the plant's right-hand side in numpy and in the kernel, for each n."""
    rows = {}
    for n in links:
        with tempfile.TemporaryDirectory() as tmp:
            r = master_run(light_build(tmp, n_links=n, native=True), repeats=repeats, warmup=1)
            rows[n] = {"rtf": r["rtf"], "per_step_us": r["per_step_us"]["total"],
                       "rhs_us": model_costs(n, repeats=3)["rhs_us"],
                       "kernel": kernel_model_costs(n)}
    return rows


#: the grounds of integrator_costs: parameter set and what it exercises
#: label -> (parameter set, start values): the grounds whose integration costs are compared
GROUND_SETS = {"viscous (the paper's)": ("closed_loop", {}), "Coulomb": ("coulomb_gait", {}),
               "Coulomb, 8 points along each link": ("coulomb_gait", {"plant.coulomb_points": 8}),
               "viscous, a patch": ("friction_patch", {}), "pegs": ("peg_field", {}),
               "5 deg slope": ("slope_traverse", {}), "stick-slip": ("stick_slip_gait", {})}


def integrator_costs(ssp, repeats=3) -> dict:
    """Per ground (GROUND_SETS) and integrator (rk4 at the set's max_step; dopri5 at the
    defaults, max_step 10 ms unless the set bounds it): wall ms per simulated second through
    the master (native FMUs), the plant's steps and rejections per second, and the final
    centre of mass's distance to a run at rtol 1e-11 (the accuracy bought)."""
    from cosim import metrics
    from cosim.master import simulate
    rows = {}
    for label, (pset, ground) in GROUND_SETS.items():
        ref = simulate(ssp, pset, start_values={**ground, "plant.integrator": 1, "plant.rtol": 1e-11,
                                                "plant.atol": 1e-13})
        end = np.array([ref["plant.w_x"][-1], ref["plant.w_y"][-1]])
        for name, code in (("rk4", 0), ("dopri5", 1)):
            start = {**ground, "plant.integrator": code}
            walls = repeat(lambda start=start, pset=pset: simulate(ssp, pset, start_values=start), repeats, 1)
            r = simulate(ssp, pset, start_values=start)
            seconds = r["time"][-1] - r["time"][0]
            taken, rejected = metrics.plant_steps_per_second(r["time"], r["plant.steps_taken"],
                                                             r["plant.steps_rejected"])
            rows[f"{label} / {name}"] = {
                "ms_per_simulated_s": stats([1e3 * w / seconds for w in walls]),
                "steps_per_s": taken, "rejected_per_s": rejected,
                "error_m": float(np.linalg.norm(np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]]) - end))}
    return rows
