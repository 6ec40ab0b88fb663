"""The pythonfmu flavour on pythonfmu's own released binary, in the hosts that still run it.

#24 asks, once the archives carry the native FMUs, whether the pythonfmu flavour can do without
the project's patched copy of pythonfmu's C++ wrapper (fmu_framework/native/pythonfmu_export):
build the plant and the controller with ``wrapper="pythonfmu"`` (pythonfmu 0.7.0's own
binary), run the closed loop in each host that loads pythonfmu FMUs here, RUNS times each, and
count the runs that end in a signal or a non-zero exit (patch 10 fixed an abort at process exit
in the ecos CLI). Prints one line per host; the vendored wrapper can go only if every count is 0.

    .venv/bin/python scripts/pythonfmu_own_binary_trial.py [--runs 200]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmu_framework.build import build_fmu  # noqa: E402
from snake_system.runners import ecos_cli_env, ecos_executable  # noqa: E402
from ssp import wiring  # noqa: E402
from ssp.package import build_system_ssp  # noqa: E402

MASTER = ("import sys; from cosim.master import simulate; "
          "simulate(sys.argv[1], 'closed_loop', stop_time=0.5, reuse=False)")


def build(folder: Path) -> Path:
    """system.ssp of the pythonfmu plant and controller on pythonfmu's own binary."""
    system = wiring.SNAKE_ROBOT
    fmus = {c: build_fmu(s, folder / f"{s.identifier}.fmu", 6, wiring.DEFAULT_EXPERIMENT, wrapper="pythonfmu")
            for c, s in system.components.items()}
    return build_system_ssp(fmus, folder / "system.ssp", system)


def hosts(ssp: Path, folder: Path) -> dict:
    """{host: (command, environment, working folder)}."""
    ecos = [str(ecos_executable()), "simulate", "--path", str(ssp), "--stopTime", "0.505", "--stepSize",
            "0.01", "--parameterSet", "closed_loop"]
    return {"project master (fmpy, in-process Python)": ([sys.executable, "-c", MASTER, str(ssp)],
                                                          dict(os.environ), Path(__file__).resolve().parents[1]),
            "ecos CLI (libpython preloaded)": (ecos, ecos_cli_env(), folder)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    args = parser.parse_args(argv)
    failures = 0
    with tempfile.TemporaryDirectory(prefix="snake_own_binary_") as tmp:
        ssp = build(Path(tmp))
        for name, (cmd, env, cwd) in hosts(ssp, Path(tmp)).items():
            bad, said = [], []
            for _ in range(args.runs):
                proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=300)
                if proc.returncode != 0:
                    bad.append(proc.returncode)
                    said.append((proc.stderr.strip().splitlines() or [""])[-1][-200:])
            failures += len(bad)
            print(f"{name}: {args.runs} runs, {len(bad)} ended badly"
                  + (f" (exit codes / signals: {sorted(set(bad))}; last lines: {sorted(set(said))})"
                     if bad else ""), flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
