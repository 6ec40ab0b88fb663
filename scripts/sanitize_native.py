"""The native FMUs under AddressSanitizer and UndefinedBehaviorSanitizer.

Builds the three native FMUs with ``-fsanitize=address,undefined`` (linux64), both archives
from them, and the C host (cosim/c_host/fmi_host.c) with the same flags, then runs every
parameter set of both archives to its stop time in the host, and a run whose start value the
plant refuses. Prints one line per run; exits 1 if any sanitizer reported anything.

    .venv/bin/python scripts/sanitize_native.py [--stop T]

tests/fmu_framework/test_native.py runs it (marked slow).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.c_host import compile_host, plan_lines  # noqa: E402
from cosim.system import as_system  # noqa: E402
from fmu_framework.compiler import compile_c  # noqa: E402
from fmu_framework.native_build import build_native_fmu  # noqa: E402
from ssp import wiring  # noqa: E402
from ssp.package import build_system_ssp  # noqa: E402

FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer",
         "-g", "-O1")
REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:")


def build(folder: Path) -> dict:
    """{archive stem: SSP} built from sanitized native FMUs in ``folder``."""
    specs = {c: s for system in wiring.SYSTEMS.values() for c, s in system.components.items()}
    fmus = {c: build_native_fmu(s, folder / f"{s.identifier}.fmu", 6, wiring.DEFAULT_EXPERIMENT,
                                platforms=("linux64",), cflags=FLAGS) for c, s in specs.items()}
    return {stem: build_system_ssp(fmus, folder / f"{stem}.ssp", system)
            for stem, system in wiring.SYSTEMS.items()}


def value_reference(archive: Path, component: str, name: str) -> int:
    """The value reference of ``component.name`` in ``archive``."""
    with zipfile.ZipFile(archive) as z, tempfile.TemporaryDirectory() as tmp:
        fmu = Path(tmp) / "x.fmu"
        fmu.write_bytes(z.read(as_system(archive).components[component].source))
        return next(v.valueReference for v in read_model_description(str(fmu)).modelVariables
                    if v.name == name)


def run(host: Path, archive: Path, parameter_set: str, stop: float, extra: list[str] | None = None):
    """(exit code, the sanitizers' reports) of one run in the host."""
    with tempfile.TemporaryDirectory(prefix="snake_asan_") as tmp:
        lines = plan_lines(archive, parameter_set, wiring.STEP_SIZE, stop, tmp, watch={"x": "plant.w_x"})
        if extra:
            lines[-1:-1] = extra                  # before the run line
        plan = Path(tmp) / "plan.txt"
        plan.write_text("\n".join(lines) + "\n")
        env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}
        env["ASAN_OPTIONS"] = "detect_leaks=1:abort_on_error=0"
        env["UBSAN_OPTIONS"] = "print_stacktrace=1"
        proc = subprocess.run([str(host), str(plan)], capture_output=True, text=True, env=env)
    reports = [line for line in proc.stderr.splitlines() if any(r in line for r in REPORTS)]
    return proc.returncode, reports


PROBES = (   # known bugs: the flags must report each (ASan or UBSan, whichever sees it first)
    "#include <stdlib.h>\nint main(void) { int *a = calloc(2, sizeof *a); volatile int i = 2; "
    "int r = a[i]; free(a); return r; }\n",
    "int main(void) { volatile int big = 2147483647; int twice = big * 2; return twice == 0; }\n")


def sanitizers_report() -> bool:
    """Whether the sanitizer build reports known bugs here (a heap read out of bounds, a signed
    overflow): a clean run below then means something."""
    for k, code in enumerate(PROBES):
        exe = compile_c({f"probe{k}.c": code.encode()}, [f"probe{k}.c"], f"probe{k}", "program", flags=FLAGS)
        proc = subprocess.run([str(exe)], capture_output=True, text=True)
        if proc.returncode == 0 or not any(r in proc.stderr for r in REPORTS):
            return False
    return True


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=None, help="stop time of every run (default: "
                        "each archive's)")
    args = parser.parse_args(argv)
    clean = True
    with tempfile.TemporaryDirectory(prefix="snake_sanitized_") as tmp:
        if not sanitizers_report():
            print("the sanitizers do not report the known bugs of the probes here: no verdict")
            return 1
        print("probe: the sanitizers report a heap read out of bounds and a signed overflow")
        archives = build(Path(tmp))
        host = compile_host(FLAGS)
        for stem, archive in archives.items():
            system = as_system(archive)
            stop = args.stop or system.experiment.stop
            for pset in system.parameter_set_names:
                code, reports = run(host, archive, pset, stop)
                clean &= code == 0 and not reports
                print(f"{stem} {pset}: exit {code}, {len(reports)} sanitizer reports", *reports[:3], sep="\n  ")
        # a refused value: fmi2Error from the set, the host stops (exit 1) without a report
        code, reports = run(host, archives["system"], "closed_loop", 0.1,
                            [f"start 0 R {value_reference(archives['system'], 'plant', 'm[1]')} -1"])
        clean &= code == 1 and not reports
        print(f"system refused m[1]=-1: exit {code} (1 expected), {len(reports)} sanitizer reports")
    print("clean" if clean else "NOT CLEAN")
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
