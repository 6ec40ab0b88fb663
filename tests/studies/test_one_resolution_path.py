"""#31 class 8: a sweep's values go through the checks ``run`` makes, before any variant runs,
whatever their source: every kind of bad value x every source (-v of run, --grid, CSV file,
TOML file). The sweep names the same variable ``run`` names, exits 2 with one line, and makes
no folder. Class 3: warnings reach the library caller and the sweep's records."""
from __future__ import annotations

import warnings

import pytest

from cosim.master import simulate
from cosim.notices import FmuWarning, SimulationWarning, StabilityWarning
from snake_cli.main import main

#: runs of whole archives and sweeps: the slow tier (make test; not make test-fast)
pytestmark = pytest.mark.slow

#: (variable, bad value, what the refusal says)
BAD = [("plant.peg_count", "0.5", "plant.peg_count=0.5 is not an integer"),
       ("plant.friction_law", "1.5", "plant.friction_law=1.5 is not an integer"),
       ("plant.patch_count", "9", "plant.patch_count=9.0 is invalid: it must be <= 4 (its declared max)"),
       ("plant.m[2]", "-1", "plant.m[2]=-1.0 is invalid: it must be > 0.0"),
       ("controller.outer_loop", "0.5", "controller.outer_loop=0.5 is not a Boolean"),
       ("plant.rtol", "1e-15", "plant.rtol=1e-15 is invalid: it must be >= 2.220446049250313e-14"),
       ("stop_time", "0", "stop_time=0.0 is invalid"),
       ("step_size", "1e-300", "step_size=1e-300 is invalid")]


def _source(kind, tmp_path, name, value) -> list[str]:
    if kind == "grid":
        return ["--grid", f"{name}={value}"]
    if kind == "csv":
        (tmp_path / "v.csv").write_text(f"{name}\n{value}\n")
        return ["--file", str(tmp_path / "v.csv")]
    (tmp_path / "v.toml").write_text(f"[[variant]]\n'{name}' = {value}\n")
    return ["--file", str(tmp_path / "v.toml")]


def _run_argv(name, value):
    if name == "stop_time":
        return ["--stop", value]
    if name == "step_size":
        return ["--step", value]
    return ["-v", f"{name}={value}"]


@pytest.mark.parametrize("name,value,said", BAD)
@pytest.mark.parametrize("kind", ["grid", "csv", "toml"])
def test_every_bad_value_from_every_source_is_refused_before_any_variant(built, tmp_path, capsys, kind,
                                                                         name, value, said):
    out = tmp_path / "sweep"
    code = main(["sweep", str(built["ssp"]), *_source(kind, tmp_path, name, value), "--out", str(out),
                 "--no-progress", "--workers", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and said in err[0], err
    assert not out.exists()
    if name not in ("stop_time", "step_size"):     # run names the same (its options are typed)
        assert main(["run", str(built["ssp"]), *_run_argv(name, value)]) == 2
        assert said in capsys.readouterr().err


def test_a_warning_reaches_the_library_caller_and_the_meta(ssp_path):
    with pytest.warns(FmuWarning, match=r"^plant: friction_law=3 \(stick-slip\) with integrator=0"):
        result = simulate(ssp_path, "stick_slip_gait", {"plant.integrator": 0}, stop_time=0.1)
    assert len(result.meta["warnings"]) == 1 and "stick-slip" in result.meta["warnings"][0]
    with pytest.warns(StabilityWarning, match="h B K_d"):
        simulate(ssp_path, "closed_loop", step_size=0.05, stop_time=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SimulationWarning)
        assert simulate(ssp_path, "closed_loop", stop_time=0.1).meta["warnings"] == []


def test_a_sweep_records_each_variants_warnings(ssp_path, tmp_path):
    from studies.sweep import run_sweep
    rows = run_sweep(ssp_path, [{"plant.integrator": 0, "stop_time": 0.1}, {"plant.integrator": 1, "stop_time": 0.1}],
                     tmp_path / "sw", base_set="stick_slip_gait", workers=1, progress=False)
    by = {r["values"]["plant.integrator"]: r for r in rows}
    assert len(by[0]["warnings"]) == 1 and "stick-slip" in by[0]["warnings"][0] and by[1]["warnings"] == []
    summary = (tmp_path / "sw" / "summary.csv").read_text()
    assert "warnings" in summary.splitlines()[0] and summary.count("stick-slip") == 1
