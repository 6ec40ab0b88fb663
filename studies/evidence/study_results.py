"""The studies tier: the figures of ``make report``'s obstacle study (studies.obstacles, the same
functions and cases), the gaits over the report's fields and lattices on both grounds.

These are the fields the contact gait was tuned on: the docs say so beside every figure.
"""
from __future__ import annotations

import numpy as np

from .catalogue import CATALOGUE, MASTER, MODEL, Column, Probe, Spec, Table, grouped_specs

GAITS = {"contact gait": "contact", "paper gait": "paper"}
GROUNDS = ("isotropic", "anisotropic")
#: the records of each gait on each ground: unit, what, format
FIELDS = {"v_min": ("m/s", "lowest mean speed of a field", ".3f"), "v_median": ("m/s", "median over the fields", ".3f"),
          "v_max": ("m/s", "highest", ".3f"), "longest_jam": ("s", "longest jam of a field", ".1f"),
          "peak_force": ("N", "largest peak force on a link", ".0f")}


def obstacles(ctx) -> dict:
    """Per gait and ground over the report's ten fields: the mean forward speed (lowest, median,
    highest), the longest jam and the largest peak force on one link."""
    from studies.obstacles import cases, study_table
    table, _ = study_table(ctx.obstacle_ssp, [c for c in cases() if c.kind == "field"])
    out = {}
    for gait, key in GAITS.items():
        for ground in GROUNDS:
            rows = [r for r in table if r["gait"] == gait and r["ground"] == ground]
            v = np.array([r["mean_v"] for r in rows], float)
            prefix = f"obstacles.{key}.{ground}"
            out.update({f"{prefix}.v_min": float(np.min(v)), f"{prefix}.v_median": float(np.median(v)),
                        f"{prefix}.v_max": float(np.max(v)),
                        f"{prefix}.longest_jam": float(max(r["longest_jam"] for r in rows)),
                        f"{prefix}.peak_force": float(max(r["peak_force"] for r in rows))})
    return out


#: each rule of the contact gait switched off alone (the phase following the body has no switch:
#: it is what gait_mode = 1 is)
ABLATIONS = {"relief": ("the relief reflex (contact_relief = 0)", {"controller.contact_relief": 0.0}),
             "jam_resolution": ("jam resolution (jam_speed = 0: never jammed)", {"controller.jam_speed": 0.0})}


def ablations(ctx) -> dict:
    """The contact gait on isotropic ground over the report's ten fields (the tuning fields),
    whole and with each rule switched off alone: the mean forward speed per field, and the mean
    of the paired differences (whole minus ablated: what the rule adds) with its 95 % bootstrap
    interval (scipy.stats.bootstrap, percentile, resampling the fields, seeded)."""
    from scipy.stats import bootstrap

    from cosim.system import as_system
    from snake_system.body import snake_parameters
    from studies.obstacles import cases, locomotion_metrics, run_cases
    fields = [c for c in cases() if c.kind == "field" and c.ground == "isotropic"]
    mass = float(snake_parameters(as_system(ctx.obstacle_ssp), "obstacle_aided").m.sum())

    def speeds(extra):
        runs = run_cases(ctx.obstacle_ssp, "obstacle_aided", fields, extra)
        return np.array([locomotion_metrics(r, mass)["mean_v"] if r is not None else np.nan for r in runs])
    whole = speeds(None)
    out = {"ablation.whole.v_mean": float(np.mean(whole))}
    for name, (_, extra) in ABLATIONS.items():
        without = speeds(extra)
        gain = whole - without
        ci = bootstrap((gain,), np.mean, confidence_level=0.95, method="percentile", n_resamples=9999,
                       rng=np.random.default_rng(0)).confidence_interval
        out.update({f"ablation.{name}.v_mean": float(np.mean(without)), f"ablation.{name}.gain": float(np.mean(gain)),
                    f"ablation.{name}.gain_low": float(ci.low), f"ablation.{name}.gain_high": float(ci.high)})
    return out


#: the closed loop's figures of merit of the design table: record suffix, metric, unit, what, format
DESIGN_FIGURES = (("v_final", "v_final", "m/s", "phase-averaged final speed", ".3f"),
                  ("v_overshoot", "v_overshoot", "%", "speed overshoot", ".1f"),
                  ("v_settling", "v_settling", "s", "speed settling time", ".1f"),
                  ("xi_overshoot", "xi_overshoot", "%", "heading overshoot", ".1f"),
                  ("xi_settling", "xi_settling", "s", "heading settling time", ".1f"),
                  ("tracking_rms", "tracking_rms", "rad", "joint tracking RMS, last 5 s", ".3f"),
                  ("peak_torque", "u_max", "N·m", "largest joint torque", ".0f"))
DESIGN_SETS = {"closed_loop": "the paper's gains (`closed_loop`)", "tuned": "the designed gains (`tuned`)"}


def design(ctx) -> dict:
    """The controller design (``make design``'s results, by its functions): the closed loop
    with the paper's gains and with the designed ones (the set ``tuned``), and the fastest
    open-loop gait the optimiser finds from the paper's (studies.design.optimise_gait)."""
    from cosim.master import simulate
    from cosim.system import as_system
    from snake_system.body import snake_parameters
    from studies.design import optimise_gait
    from studies.report import closed_loop_metrics
    system = as_system(ctx.ssp)
    out = {}
    for pset in DESIGN_SETS:
        mass = float(snake_parameters(system, pset).m.sum())
        m = closed_loop_metrics(simulate(ctx.ssp, pset), system.value_of(pset, {}, "controller.v_ref"),
                                system.value_of(pset, {}, "controller.xi_ref"), mass)
        out.update({f"design.{pset}.{suffix}": m[key] for suffix, key, *_ in DESIGN_FIGURES})
    alpha, beta, speed, tried = optimise_gait(ctx.ssp, "speed", maxiter=30)
    out.update({"design.fastest_gait.alpha": alpha, "design.fastest_gait.beta": beta,
                "design.fastest_gait.v": speed, "design.paper_gait.v": tried[0][2]})
    return out


def _register() -> None:
    specs = {}
    for gait, key in GAITS.items():
        for ground in GROUNDS:
            specs.update(grouped_specs(f"obstacles.{key}.{ground}", f"{gait}, {ground}", FIELDS))
    CATALOGUE.add(Probe("obstacles", "studies", specs, MODEL + MASTER + ("studies/obstacles.py",
                                                                          "studies/sweep/*.py"), obstacles,
                        "the obstacle study of make report, the ten fields of seeds 1-10, 60 s each"))
    design_specs = {f"design.{pset}.{suffix}": Spec(unit, f"{label}: {text}", fmt)
                    for pset, label in DESIGN_SETS.items() for suffix, _, unit, text, fmt in DESIGN_FIGURES}
    design_specs.update({"design.fastest_gait.alpha": Spec("rad", "fastest open-loop gait found: alpha", ".2f"),
                         "design.fastest_gait.beta": Spec("rad", "fastest open-loop gait found: beta", ".2f"),
                         "design.fastest_gait.v": Spec("m/s", "its mean speed over the last 10 s", ".2f"),
                         "design.paper_gait.v": Spec("m/s", "the paper's gait (the optimiser's start): mean speed "
                                                            "over the last 10 s", ".2f")})
    CATALOGUE.add(Probe("design", "studies", design_specs, MODEL + MASTER + ("studies/design.py", "studies/report.py",
                                                                             "experiments/*.json"), design,
                        "the closed loop with the paper's and the designed gains; the fastest gait"))
    CATALOGUE.tables["design"] = Table(
        "design", "gains (closed loop, 20 s)", tuple(Column(f"{text} [{unit}]", f".{suffix}")
                                                     for suffix, _, unit, text, _ in DESIGN_FIGURES),
        tuple((label, f"design.{pset}") for pset, label in DESIGN_SETS.items()), "studies")
    ablation_specs = {"ablation.whole.v_mean": Spec("m/s", "contact gait, isotropic ground, the ten tuning fields: "
                                                           "mean forward speed", ".3f")}
    for name, (label, _) in ABLATIONS.items():
        ablation_specs.update(grouped_specs(f"ablation.{name}", f"without {label}", {
            "v_mean": ("m/s", "mean forward speed over the fields", ".3f"),
            "gain": ("m/s", "what the rule adds: mean paired difference", "+.3f"),
            "gain_low": ("m/s", "its 95 % bootstrap interval, low end", "+.3f"),
            "gain_high": ("m/s", "its 95 % bootstrap interval, high end", "+.3f")}))
    CATALOGUE.add(Probe("ablations", "studies", ablation_specs, MODEL + MASTER + ("studies/obstacles.py",
                                                                                 "studies/sweep/*.py"), ablations,
                        "the contact gait with each rule switched off alone, the ten tuning fields"))
    CATALOGUE.tables["ablations"] = Table(
        "ablations", "contact gait, isotropic ground, fields of seeds 1–10 (the tuning fields)",
        (Column("mean speed [m/s]", ".v_mean"), Column("the rule adds [m/s]", ".gain"),
         Column("95 % interval, low", ".gain_low"), Column("95 % interval, high", ".gain_high")),
        (("whole gait", "ablation.whole"), *((f"without {label}", f"ablation.{name}")
                                             for name, (label, _) in ABLATIONS.items())), "studies")
    CATALOGUE.tables["obstacles"] = Table(
        "obstacles", "gait, ground (fields of seeds 1–10: the tuning fields)",
        (Column("lowest [m/s]", ".v_min"), Column("median [m/s]", ".v_median"), Column("highest [m/s]", ".v_max"),
         Column("longest jam [s]", ".longest_jam"), Column("peak force [N]", ".peak_force")),
        tuple((f"{gait}, {ground}", f"obstacles.{key}.{ground}") for gait, key in GAITS.items() for ground in GROUNDS),
        "studies")


_register()
