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


#: the held-out study's gaits (studies.obstacle_evaluation.GAITS): record key, label
STUDY_GAITS = {"contact gait": "contact", "without phase following": "no_phase_following",
               "without the relief reflex": "no_relief", "without jam resolution": "no_jam_resolution",
               "paper gait": "paper"}
#: per gait on the evaluation fields: record suffix, (unit, what, format), where in summary()
STUDY_FIGURES = {
    "v_median": (("m/s", "median mean forward speed over the 100 evaluation fields", ".3f"), ("speed", "median")),
    "v_p5": (("m/s", "its 5th percentile", ".3f"), ("speed", "p5")),
    "at_target": (("%", "fields at >= 0.2 m/s", ".0f"), ("at_target",)),
    "at_stretch": (("%", "fields at >= 0.3 m/s", ".0f"), ("at_stretch",)),
    "jam_median": (("s", "longest contiguous jam of a field, median", ".1f"), ("jam", "median")),
    "jam_p95": (("s", "its 95th percentile", ".1f"), ("jam", "p95")),
    "jam_within": (("%", "fields whose longest jam is <= 3 s", ".0f"), ("jam_within",)),
    "force_median": (("N", "peak force on one link, median over the fields", ".0f"), ("force", "median")),
    "force_p95": (("N", "its 95th percentile", ".0f"), ("force", "p95")),
    "force_within": (("%", "fields whose peak force is <= 300 N", ".0f"), ("force_within",)),
    "cot_median": (("", "cost of transport, median over the fields that move (>= 0.05 m/s)", ".2f"),
                   ("cot", "median")),
    "escape_median": (("s", "a jam's length (from its start to the escape), median over all jams", ".1f"),
                      ("escape", "median")),
    "escape_p95": (("s", "its 95th percentile", ".1f"), ("escape", "p95")),
    "escape_n": (("", "jams over the 100 fields", ".0f"), ("escape", "n")),
}
PERCENT = {"at_target", "at_stretch", "jam_within", "force_within"}
#: the figures the evaluation table shows (the rest are cited in the text)
TABLE_COLUMNS = {"v_median": "median speed [m/s]", "v_p5": "5th percentile [m/s]", "at_target": ">= 0.2 m/s [%]",
                 "jam_median": "longest jam, median [s]", "jam_within": "jam <= 3 s [%]",
                 "force_median": "peak force, median [N]", "force_within": "<= 300 N [%]", "cot_median": "CoT, median"}
STUDY_FIELDS = {"tuning": "the tuning fields (seeds 1-20 and the lattices)",
                "evaluation": "the 100 evaluation fields"}


def obstacle_study(ctx) -> dict:
    """The held-out obstacle study (studies.obstacle_evaluation: about 800 runs of 60 s, read
    from build/obstacle_study/runs.json where it holds them for the same inputs)."""
    from studies.obstacle_evaluation import ABLATIONS, run_study, summary, write_outputs

    from .store import ROOT
    folder = ROOT / "build" / "obstacle_study"
    figures = summary(run_study(ctx.obstacle_ssp, folder, progress=False))
    write_outputs(figures, folder)
    out = {}
    for gait, key in STUDY_GAITS.items():
        g = figures["gaits"][gait]
        for suffix, (_, path) in STUDY_FIGURES.items():
            value = g
            for step in path:
                value = value[step]
            out[f"obstacle_study.{key}.{suffix}"] = 100.0 * value if suffix in PERCENT else value
    for fields in STUDY_FIELDS:
        out[f"obstacle_study.{fields}.whole.v_mean"] = figures[fields]["contact gait"]["mean"]
        for gait in ABLATIONS:
            a = figures[fields][gait]
            prefix = f"obstacle_study.{fields}.{STUDY_GAITS[gait]}"
            out.update({f"{prefix}.gain": a["gain"], f"{prefix}.low": a["low"], f"{prefix}.high": a["high"]})
    for fields, grip in figures["grip"].items():
        out.update({f"obstacle_study.grip.{fields}.{k}": grip[k] for k in ("contact", "paper", "ratio")})
    return out


#: the contact's convergence cases (studies.obstacle_evaluation.CONVERGENCE): record key
CONVERGENCE_KEYS = ("set", "step_half", "step_quarter", "k_2", "k_4", "k_8")


def contact_convergence(ctx) -> dict:
    """The peak force on one link as the step is refined and the contact stiffened
    (studies.obstacle_evaluation.contact_convergence)."""
    from studies.obstacle_evaluation import CONVERGENCE
    from studies.obstacle_evaluation import contact_convergence as measure
    r = measure(ctx.obstacle_ssp)
    return {f"contact_convergence.{key}.{field}": r[name][field]
            for key, name in zip(CONVERGENCE_KEYS, CONVERGENCE) for field in ("first_peak", "late_peak")}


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
    _register_obstacle_study()
    CATALOGUE.tables["obstacles"] = Table(
        "obstacles", "gait, ground (fields of seeds 1–10: the tuning fields)",
        (Column("lowest [m/s]", ".v_min"), Column("median [m/s]", ".v_median"), Column("highest [m/s]", ".v_max"),
         Column("longest jam [s]", ".longest_jam"), Column("peak force [N]", ".peak_force")),
        tuple((f"{gait}, {ground}", f"obstacles.{key}.{ground}") for gait, key in GAITS.items() for ground in GROUNDS),
        "studies")



def _register_obstacle_study() -> None:
    """The held-out obstacle study's records and tables, and the contact's convergence."""
    study_specs = {}
    for gait, key in STUDY_GAITS.items():
        study_specs.update(grouped_specs(f"obstacle_study.{key}", f"{gait}, isotropic ground",
                                         {suffix: spec for suffix, (spec, _) in STUDY_FIGURES.items()}))
    for fields, label in STUDY_FIELDS.items():
        study_specs[f"obstacle_study.{fields}.whole.v_mean"] = Spec(
            "m/s", f"contact gait, isotropic ground, {label}: mean forward speed", ".3f")
        for gait, key in STUDY_GAITS.items():
            if gait.startswith("without"):
                study_specs.update(grouped_specs(f"obstacle_study.{fields}.{key}", f"{label}, {gait}", {
                    "gain": ("m/s", "what the rule adds: mean paired difference", "+.3f"),
                    "low": ("m/s", "its 95 % bootstrap interval (BCa), low end", "+.3f"),
                    "high": ("m/s", "its 95 % bootstrap interval (BCa), high end", "+.3f")}))
    for fields, label in (("evaluation", "among the evaluation fields"), ("open", "without pegs")):
        study_specs.update(grouped_specs(f"obstacle_study.grip.{fields}", f"the paper's ground, {label}", {
            "contact": ("m/s", "contact gait, mean forward speed", ".3f"),
            "paper": ("m/s", "paper gait, mean forward speed", ".3f"),
            "ratio": ("", "contact gait / paper gait", ".2f")}))
    CATALOGUE.add(Probe("obstacle_study", "studies", study_specs,
                        MODEL + MASTER + ("studies/obstacle_evaluation.py", "studies/obstacles.py"), obstacle_study,
                        "the obstacle study on held-out fields (make study-obstacles): about 800 runs of 60 s"))
    from studies.obstacle_evaluation import CONVERGENCE
    convergence = {}
    for key, name in zip(CONVERGENCE_KEYS, CONVERGENCE):
        convergence.update(grouped_specs(f"contact_convergence.{key}", f"contact gait, tuning field 1, {name}", {
            "first_peak": ("N", "peak force on one link within 1 s of the first contact", ".1f"),
            "late_peak": ("N", "peak force on one link from 10 s to 20 s", ".0f")}))
    study_code = ("studies/obstacle_evaluation.py", "studies/obstacles.py")
    CATALOGUE.add(Probe("contact_convergence", "studies", convergence, MODEL + MASTER + study_code,
                        contact_convergence, "the peak contact force as the step is refined and the contact stiffened"))
    CATALOGUE.tables["contact_convergence"] = Table(
        "contact_convergence", "contact gait, tuning field of seed 1, 20 s",
        (Column("peak force within 1 s of the first contact [N]", ".first_peak"),
         Column("peak force, 10 s to 20 s [N]", ".late_peak")),
        tuple((name, f"contact_convergence.{key}") for key, name in zip(CONVERGENCE_KEYS, CONVERGENCE)), "studies")
    CATALOGUE.tables["obstacle_evaluation"] = Table(
        "obstacle_evaluation", "gait (isotropic ground, the 100 evaluation fields)",
        tuple(Column(heading, f".{suffix}") for suffix, heading in TABLE_COLUMNS.items()),
        tuple((gait, f"obstacle_study.{key}") for gait, key in STUDY_GAITS.items()), "studies")
    for fields, label in STUDY_FIELDS.items():
        CATALOGUE.tables[f"obstacle_ablations_{fields}"] = Table(
            f"obstacle_ablations_{fields}", f"contact gait, isotropic ground, {label}",
            (Column("what the rule adds [m/s]", ".gain"), Column("95 % interval, low", ".low"),
             Column("95 % interval, high", ".high")),
            tuple((gait, f"obstacle_study.{fields}.{STUDY_GAITS[gait]}") for gait in STUDY_GAITS
                  if gait.startswith("without")), "studies")


_register()
