"""The benchmark's tables (Markdown) from one run's result, and the ratios its targets are stated
in.
"""
from __future__ import annotations

from ssp import wiring

from .targets import NATIVE_TARGETS, TARGETS


def derived(r) -> dict:
    """The ratios the targets are stated in, from medians of this one run."""
    out = _derived_builds(r)
    if "native" in r:
        nat = r["native"]
        m = nat["master"]
        out["native_over_pythonfmu"] = m["pythonfmu pair"]["per_step_us"]["total"]["median"] \
            / m["native pair"]["per_step_us"]["total"]["median"]
        out["native_fmpy_over_numpy"] = nat["fmpy_simulate"]["rtf_without_startup"] / r["baseline"]["rtf"]["median"]
        out["sweep_over_today"] = nat["sweep"]["native pair, npz"] / nat["sweep"]["pythonfmu pair, CSV"]
    return out


def _derived_builds(r) -> dict:
    b = r["builds"]
    total = {name: x["per_step_us"]["total"]["median"] for name, x in b.items()}
    walls = {name: x["wall_s"]["median"] for name, x in b.items()}
    base_wall = r["baseline"]["wall_s"]["median"]
    comp = r["components"]
    return {
        "step_over_null": total["kernel build"] / total["null pair"],
        "numpy_step_over_null": total["numpy build"] / total["null pair"],
        "speedup_over_numpy": base_wall / walls["kernel build"],
        "numpy_build_speedup_over_numpy": base_wall / walls["numpy build"],
        "controller_over_null": comp["kernel build"]["controller"]["median"]
        / comp["null pair"]["controller"]["median"],
        "plant_over_null": comp["kernel build"]["plant"]["median"] / comp["null pair"]["plant"]["median"],
        "fmpy_over_numpy": r["fmpy_simulate"]["rtf_without_startup"] / r["baseline"]["rtf"]["median"],
        "kernel_step_speedup": r["model"]["rk4_step_us"]["median"]
        / r["scaling"][6]["kernel"]["rk4_step_us"]["median"] if r["scaling"][6]["kernel"] else None,
    }


def _st(x, fmt="{:.1f}"):
    """median (min–max) of a statistic."""
    return f"{fmt.format(x['median'])} ({fmt.format(x['min'])}–{fmt.format(x['max'])})"


def _ok(good) -> str:
    return "met" if good else "**not met**"


def format_report(r) -> str:
    """The benchmark's tables (Markdown) from one run's result: per-step costs of the builds,
    the targets, the scaling in n, the ground features and the native routes."""
    lines = _step_table(r) + _targets_table(r) + _scaling_table(r)
    lines += [""] + format_ground(r["ground"])
    if "native" in r:
        lines += [""] + _native_table(r)
    if "integrators" in r:
        lines += [""] + format_integrators(r["integrators"])
    if "contact_loop" in r and "sensing_cost" in r:
        from .obstacles import format_obstacles
        lines += [""] + format_obstacles(r)
    if "fit" in r:
        from .fit import format_fit
        lines += [""] + format_fit(r["fit"])
    if "batch" in r:
        from .batch import format_batch
        lines += [""] + format_batch(r["batch"])
    return "\n".join(lines)


def _native_table(r) -> list[str]:
    nat, st, ok = r["native"], _st, _ok
    m = nat["master"]
    limit = nat["limit"]["per_step_us"]["median"] if nat["limit"] else None
    base_us = 1e6 * r["baseline"]["wall_s"]["median"] / (wiring.STOP_TIME / wiring.STEP_SIZE)
    fmpy_us = 1e6 * wiring.STEP_SIZE / nat["fmpy_simulate"]["rtf_without_startup"] \
        if nat["fmpy_simulate"]["rtf_without_startup"] else float("nan")
    rows = [("in-process numpy model + controller, no FMUs", base_us, None),
            ("project master, pythonfmu pair (kernel build, patched wrapper)",
             m["pythonfmu pair"]["per_step_us"]["total"]["median"], m["pythonfmu pair"]),
            ("project master, native pair, its Python stepping loop",
             m["native pair, Python loop"]["per_step_us"]["total"]["median"], m["native pair, Python loop"]),
            ("project master, native pair (its C stepping loop)", m["native pair"]["per_step_us"]["total"]["median"],
             m["native pair"]),
            ("`fmpy simulate build/system.ssp`, start-up subtracted", fmpy_us, None),
            ("C host (cosim/c_host/fmi_host.c), stepping", nat["c_host"]["per_step_us"]["median"], None)]
    if limit:
        rows.append(("the limit: both kernels in one C program (cosim/c_host/limit.c)", limit, None))
    lines = ["| route (closed loop, 20 s, n = 6) | µs per step, median | / the limit | real-time factor |",
             "|---|---|---|---|"]
    for label, us, run in rows:
        ratio = f"{us / limit:.1f}" if limit else "–"
        rtf = st(run["rtf"], "{:.0f}") if run else f"{1e6 * wiring.STEP_SIZE / us:.0f}"
        lines.append(f"| {label} | {us:.2f} | {ratio} | {rtf} |")
    d = r["derived"]
    sweep = nat["sweep"]
    lines += ["", "| target | measured | target |", "|---|---|---|",
              f"| native pair / pythonfmu pair under the project master (speed-up) | "
              f"{d['native_over_pythonfmu']:.1f} | ≥ {NATIVE_TARGETS['native_over_pythonfmu']:g}: "
              f"{ok(d['native_over_pythonfmu'] >= NATIVE_TARGETS['native_over_pythonfmu'])} |",
              f"| `fmpy simulate` of the native archive without start-up / the in-process numpy model | "
              f"{d['native_fmpy_over_numpy']:.1f} | ≥ {NATIVE_TARGETS['fmpy_over_numpy']:g}: "
              f"{ok(d['native_fmpy_over_numpy'] >= NATIVE_TARGETS['fmpy_over_numpy'])} |",
              *[f"| sweep, one worker, {name}: variants per minute | {rate:.0f} | |" for name, rate in sweep.items()],
              f"| sweep worker, native + npz / today's (pythonfmu + CSV) | {d['sweep_over_today']:.1f} | ≥ "
              f"{NATIVE_TARGETS['sweep_over_today']:g}: "
              f"{ok(d['sweep_over_today'] >= NATIVE_TARGETS['sweep_over_today'])} |"]
    if nat["limit"]:
        lines.append(f"| the C host and the limit land at the same final centre of mass | "
                     f"{nat['c_host']['final_com']} / {nat['limit']['final_com']} | equal |")
    return lines


def _step_table(r) -> list[str]:
    b, c, st = r["builds"], r["components"], _st
    m = r["machine"]
    names = ("null pair", "numpy build", "kernel build")
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; Python {m['python']}, numpy "
        f"{m['numpy']}, fmpy {m['fmpy']}, pythonfmu {m['pythonfmu']}; {m['date']}",
        f"closed loop, {r['stop_time']:g} s, step {r['step_size']:g} s "
        f"({b['kernel build']['steps']} steps), n = 6; median (min–max) of repeats after a warm-up; "
        "the shipped build's steps: " + ", ".join(f"{c} {k}" for c, k in r["kernels"].items()),
        "",
        "| per communication step [µs] | do-nothing pair (pythonfmu) | numpy build (pythonfmu) | shipped build |",
        "|---|---|---|---|",
    ]
    for key, label in (("plant", "plant doStep"), ("controller", "controller doStep"),
                       ("exchange", "exchanges (get/set, controller feedthrough, master)"),
                       ("checks", "master's checks (finite values, signals, deadline)"),
                       ("setup_and_teardown", "set-up and teardown, per step"),
                       ("total", "total")):
        lines.append(f"| {label} | " + " | ".join(st(b[n]["per_step_us"][key]) for n in names) + " |")
    lines.append("| real-time factor | " + " | ".join(st(b[n]["rtf"]) for n in names) + " |")
    lines.append("| plant: doStep + its get/set | " + " | ".join(st(c[n]["plant"]) for n in names) + " |")
    lines.append("| controller: doStep + its get/set | " + " | ".join(st(c[n]["controller"]) for n in names) + " |")
    return lines


def _targets_table(r) -> list[str]:
    d, st, ok = r["derived"], _st, _ok
    base = r["baseline"]
    fm = r["fmpy_simulate"]
    so = r["sweep_overhead"]
    lines = [
        "",
        "| quantity | value | target |",
        "|---|---|---|",
        f"| in-process numpy model + controller, no FMUs: real-time factor | {st(base['rtf'])} | |",
        f"| master step, shipped build / do-nothing pair | {d['step_over_null']:.2f} | ≤ "
        f"{TARGETS['step_over_null']:g}: {ok(d['step_over_null'] <= TARGETS['step_over_null'])} |",
        f"| master step, numpy build / do-nothing pair | {d['numpy_step_over_null']:.2f} | |",
        f"| whole 20 s simulate(), speed-up over the in-process numpy model (shipped build) | "
        f"{d['speedup_over_numpy']:.2f} | ≥ {TARGETS['speedup_over_numpy']:g}: "
        f"{ok(d['speedup_over_numpy'] >= TARGETS['speedup_over_numpy'])} |",
        f"| the same, numpy build | {d['numpy_build_speedup_over_numpy']:.2f} | |",
        f"| controller doStep + get/set / its do-nothing twin | {d['controller_over_null']:.2f} | ≤ "
        f"{TARGETS['controller_over_null']:g}: {ok(d['controller_over_null'] <= TARGETS['controller_over_null'])} |",
        f"| plant doStep + get/set / its do-nothing twin | {d['plant_over_null']:.2f} | |",
        f"| set-up of a run, first in a process [ms] | {r['setup']['first_ms']:.0f} | |",
        f"| set-up of a run, later runs (FMUs kept loaded) [ms] | {st(r['setup']['later_ms'])} | ≤ "
        f"{TARGETS['setup_ms']:g}: {ok(r['setup']['later_ms']['median'] <= TARGETS['setup_ms'])} |",
        f"| `fmpy simulate build/system.ssp`: whole command, real-time factor | {st(fm['rtf'])} | |",
        f"| … its start-up (one-step run) [s], share of the whole command | "
        f"{fm['startup_s']['median']:.2f}, {100 * fm['startup_share']:.0f} % | |",
        f"| … without start-up, real-time factor / in-process numpy model | "
        f"{fm['rtf_without_startup']:.0f}, {d['fmpy_over_numpy']:.2f} | ≥ {TARGETS['fmpy_over_numpy']:g}: "
        f"{ok(d['fmpy_over_numpy'] >= TARGETS['fmpy_over_numpy'])} |",
        f"| … with `--output-file`: fmpy's CSV writer adds [s] | {fm['csv_s']:.2f} | |",
        f"| `snake-cosim --help` [s] | {st(r['cli']['help'], '{:.3f}')} | ≤ {TARGETS['help_s']:g}: "
        f"{ok(r['cli']['help']['median'] <= TARGETS['help_s'])} |",
        f"| `snake-cosim run build/system.ssp` [s], / `fmpy simulate build/system.ssp` in the same "
        f"turns | {st(r['cli']['run'], '{:.2f}')}, {r['cli']['run_over_fmpy']:.2f} | ≤ "
        f"{TARGETS['run_over_fmpy']:g}: {ok(r['cli']['run_over_fmpy'] <= TARGETS['run_over_fmpy'])} |",
        f"| one RK4 step of the plant: numpy / kernel (10 per call) [µs] | {r['model']['rk4_step_us']['median']:.1f} / "
        f"{r['scaling'][6]['kernel']['rk4_step_us']['median']:.2f} | |" if r["scaling"][6]["kernel"] else
        "| kernel | not built (no C compiler) | |",
        f"| final centre of mass vs a 1 ms step run | {100 * r['accuracy']['final_com_rel_error_vs_1ms']:.3f} % "
        f"| ≤ 0.5 %: {ok(r['accuracy']['final_com_rel_error_vs_1ms'] <= 0.005)} |",
        f"| peak RSS of one run (VmHWM of a fresh process) [MB] | {r['peak_rss_mb']:.0f} | ≤ "
        f"{TARGETS['rss_mb']:g}: {ok(r['peak_rss_mb'] <= TARGETS['rss_mb'])} |",
        *[f"| sweep, {w} worker{'s' if int(w) > 1 else ''}: variants per minute (20 s runs, pool "
          f"start-up included) | {rate:.0f} | |" for w, rate in r["sweep_variants_per_minute"].items()],
        f"| sweep: per-variant overhead outside stepping (one worker) | {100 * so['overhead']:.0f} % | ≤ "
        f"{100 * TARGETS['sweep_overhead']:.0f} %: {ok(so['overhead'] <= TARGETS['sweep_overhead'])} |",
        "",
        "| links n | real-time factor (master, native pair) | per step [µs] | plant rhs, numpy [µs] "
        "| plant rhs, kernel (a quarter of an RK4 step) [µs] | target |",
        "|---|---|---|---|---|---|",
    ]
    return lines


def _scaling_table(r) -> list[str]:
    st, ok, lines = _st, _ok, []
    for n, row in r["scaling"].items():
        target = ""
        if int(n) == 48:
            target = f"≥ {TARGETS['rtf_n48']:g}: {ok(row['rtf']['median'] >= TARGETS['rtf_n48'])}"
        kern = f"{row['kernel']['rhs_us']['median']:.2f}" if row["kernel"] else "–"
        lines.append(f"| {n} | {st(row['rtf'])} | {st(row['per_step_us'])} | "
                     f"{row['rhs_us']['median']:.1f} | {kern} | {target} |")
    return lines


def format_ground(g) -> list[str]:
    """The ground features' cost table (and the default against the model before them)."""
    def st(x):
        return f"{x['median']:.1f} ({x['min']:.1f}–{x['max']:.1f})"
    lines = ["| plant ground | rhs, numpy [µs] | one RK4 step, numpy [µs] | one RK4 step, kernel (one call) [µs] "
             "| sub-steps per 10 ms | plant per 10 ms step, numpy / kernel [µs] |",
             "|---|---|---|---|---|---|"]
    for name, row in g["features"].items():
        k_step = st(row["kernel_step_us"]) if "kernel_step_us" in row else "–"
        k_comm = f"{row['kernel_per_comm_step_us']:.1f}" if "kernel_step_us" in row else "–"
        lines.append(f"| {name} | {st(row['rhs_us'])} | {st(row['rk4_step_us'])} | {k_step} | "
                     f"{row['substeps']} | {row['per_comm_step_us']:.0f} / {k_comm} |")
    b = g["before"]
    if b:
        lines += ["", f"default (viscous) right-hand side now {st(b['rhs_now_us'])} us against "
                      f"{st(b['rhs_before_us'])} us at {b['commit']} (recorded {b['recorded']}, "
                      f"another run; same numbers bit for bit then): ratio {b['ratio']:.2f}"]
    return lines


def format_integrators(rows: dict) -> list[str]:
    """The table of :func:`integrator_costs`."""
    lines = ["| ground / integrator (20 s, master, native FMUs) | wall ms per simulated s | plant steps per s "
             "| rejected per s | final CoM vs rtol 1e-11 [m] |", "|---|---|---|---|---|"]
    for key, row in rows.items():
        lines.append(f"| {key} | {_st(row['ms_per_simulated_s'], '{:.2f}')} | {row['steps_per_s']:.0f} | "
                     f"{row['rejected_per_s']:.1f} | {row['error_m']:.1e} |")
    return lines
