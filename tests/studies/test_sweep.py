"""Variant runs: grids and files, SSP parameter sets per variant, failure isolation, resume,
local processes and a Dask cluster giving the same bits."""
from __future__ import annotations

import csv
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssv
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.master import simulate
from cosim.results import read_csv
from cosim.system import read_system
from studies.sweep import grid, parse_grid, read_variants_file, run_sweep

STOP = 2.0


def read_summary(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_grid_parsing_and_product():
    assert parse_grid("alpha=0.3:0.9:4") == ("alpha", pytest.approx([0.3, 0.5, 0.7, 0.9]))
    assert parse_grid("plant.c_n=1,5,10") == ("plant.c_n", [1.0, 5.0, 10.0])
    assert parse_grid("outer_loop=true,false") == ("outer_loop", [True, False])
    rows = grid({"a": [1, 2], "b": [3, 4, 5]})
    assert rows[:2] == [{"a": 1, "b": 3}, {"a": 1, "b": 4}] and len(rows) == 6
    for bad in ("alpha", "alpha=", "alpha=1:2", "alpha=x,y", "alpha=0:1:0"):
        with pytest.raises(ValueError, match="grid"):
            parse_grid(bad)


def test_variant_files(tmp_path):
    (tmp_path / "v.csv").write_text("alpha,plant.c_n[2],stop_time\n0.4,5,3\n0.6,,3\n")
    assert read_variants_file(tmp_path / "v.csv") == [
        {"alpha": 0.4, "plant.c_n[2]": 5.0, "stop_time": 3.0}, {"alpha": 0.6, "stop_time": 3.0}]
    (tmp_path / "v.toml").write_text('[[variant]]\nalpha = 0.4\n"controller.v_ref" = 0.5\n\n'
                                     '[[variant]]\nouter_loop = false\n')
    assert read_variants_file(tmp_path / "v.toml") == [
        {"alpha": 0.4, "controller.v_ref": 0.5}, {"outer_loop": False}]


def test_names_resolve_to_fmu_parameters(ssp_path):
    system = read_system(ssp_path)
    q = system.resolve({"alpha": 0.5, "plant.c_n": 3.0, "m[2]": 2.0, "step_size": 0.005})
    assert q["controller.alpha"] == 0.5 and q["plant.m[2]"] == 2.0 and q["step_size"] == 0.005
    assert [k for k in q if k.startswith("plant.c_n[")] == [f"plant.c_n[{i}]" for i in range(1, 7)]
    with pytest.raises(ValueError, match="'wingspan': no such parameter"):
        system.resolve({"wingspan": 1.0})
    with pytest.raises(ValueError, match="'plant.alpha': no such parameter"):
        system.resolve({"plant.alpha": 1.0})


@pytest.fixture(scope="module")
def local_sweep(ssp_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_local")
    variants = grid({"alpha": [0.3, 0.6], "beta": [0.8, 1.2]})
    variants += [{"Kp_phi": 1e9}, {"plant.c_n": 20.0, "step_size": 0.005}]
    for v in variants:
        v["stop_time"] = STOP
    rows = run_sweep(ssp_path, variants, out, base_set="straight_gait", workers=2, progress=False)
    return out, variants, rows


@pytest.mark.slow
def test_failures_are_isolated_and_recorded(local_sweep):
    out, variants, rows = local_sweep
    assert [r["status"] for r in rows] == ["ok"] * 4 + ["failed", "ok"]
    assert "numerical blow-up" in rows[4]["reason"] and rows[4]["values"]["controller.Kp_phi"] == 1e9
    summary = read_summary(out / "summary.csv")
    assert [s["status"] for s in summary] == [r["status"] for r in rows]
    for s, r in zip(summary, rows):
        if r["status"] == "ok":
            assert float(s["mean_v"]) == pytest.approx(r["mean_v"], rel=1e-12)
            assert float(s["max_abs_u"]) > 0
    assert not list(out.rglob("*.part"))


def test_each_variant_is_an_ssp_parameter_set_that_reruns_it_exactly(ssp_path, local_sweep):
    """The .ssv holds base set + variant with names component.variable; applying it alone
    (start values, no base set) reproduces the variant's CSV bit for bit."""
    out, _, rows = local_sweep
    r = rows[5]
    ps = read_ssv(str(out / "variants" / f"{r['id']}.ssv"))       # schema-validated
    values = {p.name: (p.value == "true") if p.type == "Boolean" else float(p.value) for p in ps.parameters}
    assert values["plant.c_n[4]"] == 20.0 and values["controller.outer_loop"] is False
    rerun = simulate(ssp_path, "straight_gait", start_values=values, step_size=0.005, stop_time=STOP)
    saved = read_csv(out / "variants" / f"{r['id']}.csv")
    for name in saved.dtype.names:
        np.testing.assert_array_equal(saved[name], rerun[name])
    meta = (out / "variants" / f"{r['id']}.meta.json").read_text()
    assert '"fmpy": "0.3.32"' in meta and '"status": "ok"' in meta and "wall_s" in meta


def test_interrupted_sweep_resumes(ssp_path, local_sweep, tmp_path):
    out, variants, rows = local_sweep
    missing = rows[1]["id"]
    (out / "variants" / f"{missing}.meta.json").unlink()
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "variants").glob("*.csv")}
    submitted = []

    class Counting(ThreadPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            submitted.append(args[2])
            return super().submit(fn, *args, **kwargs)

    with Counting(1) as ex:
        again = run_sweep(ssp_path, variants, out, base_set="straight_gait", executor=ex, progress=False)
    assert len(submitted) == 1 and again[1]["id"] == missing
    assert [r["status"] for r in again] == [r["status"] for r in rows]
    for name, m in mtimes.items():
        if not name.startswith(missing):
            assert (out / "variants" / name).stat().st_mtime_ns == m


LOOPBACK = ("127.0.0.1", "::1")


def listening_addresses() -> list[str]:
    """The addresses of every listening socket of this process and its children (psutil)."""
    import psutil
    found = []
    for proc in [psutil.Process(), *psutil.Process().children(recursive=True)]:
        try:
            connections = proc.net_connections(kind="inet")
        except psutil.Error:                          # a child that just ended
            continue
        found += [c.laddr.ip for c in connections if c.status == psutil.CONN_LISTEN]
    return found


def test_a_local_sweep_and_its_workers_listen_on_no_socket(ssp_path, tmp_path):
    """The sweep's own pool talks to its workers through pipes: while its workers are up (a
    sweep done, the pool not yet closed), no process of the sweep listens on any address."""
    import psutil

    from studies.sweep.pool import LocalPool
    with LocalPool(2) as pool:
        pool.warm(str(ssp_path))
        run_sweep(ssp_path, [{"alpha": 0.4, "stop_time": 0.2}], tmp_path, base_set="straight_gait",
                  progress=False, pool=pool)
        assert len(psutil.Process().children(recursive=True)) >= 2
        assert listening_addresses() == []


@pytest.mark.slow
def test_dask_cluster_gives_the_same_bits(ssp_path, local_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    out, variants, rows = local_sweep
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dask_rows = run_sweep(ssp_path, variants, tmp_path, base_set="straight_gait",
                              client=client, progress=False)
        addresses = listening_addresses()
    assert addresses and all(ip in LOOPBACK for ip in addresses), addresses       # the scheduler, the workers
    assert [r["status"] for r in dask_rows] == [r["status"] for r in rows]
    for r in rows:
        a = (out / "variants" / f"{r['id']}.csv").read_bytes()
        b = (tmp_path / "variants" / f"{r['id']}.csv").read_bytes()
        assert a == b


@pytest.mark.slow
def test_cli_sweep(ssp_path, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ssp", "sweep", str(ssp_path), "--grid",
                           "alpha=0.3:0.5:2", "--set", "straight_gait", "--stop", "1",
                           "--out", str(tmp_path), "--workers", "1"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "2 variants, 0 failed" in proc.stdout and "ETA" in proc.stderr
    assert len(read_summary(tmp_path / "summary.csv")) == 2
    bad = subprocess.run([sys.executable, "-m", "ssp", "sweep", str(ssp_path), "--grid", "wingspan=1,2",
                          "--out", str(tmp_path / "b")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.strip() == (
        "error: parameter 'wingspan': no such parameter (components: plant, controller)")


def test_grid_points_carry_no_float_noise():
    _, values = parse_grid("alpha=0.3:0.9:7")
    assert values == [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]           # not 0.6000000000000001


def test_open_loop_summaries_have_no_heading_error(ssp_path, tmp_path):
    rows = run_sweep(ssp_path, [{"alpha": 0.5, "stop_time": 1.0}], tmp_path, base_set="straight_gait",
                     workers=1, progress=False)
    assert rows[0]["status"] == "ok" and rows[0]["final_heading_error"] == ""
    assert read_summary(tmp_path / "summary.csv")[0]["final_heading_error"] == ""


def _lxml_parameter_set(name, merged, types) -> bytes:
    """The ParameterSet as lxml's tree and pretty printer give it: the reference the
    fragment-built text of variant_ssv must equal byte for byte."""
    from lxml import etree

    from ssp.package import NS, SSV, value_text
    root = etree.Element(f"{SSV}ParameterSet", nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    params = etree.SubElement(root, f"{SSV}Parameters")
    for key in sorted(merged):
        comp, var = key.split(".", 1)
        p = etree.SubElement(params, f"{SSV}Parameter", name=key)
        etree.SubElement(p, f"{SSV}{types[comp][var]}", value=value_text(types[comp][var], merged[key]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


_XML_TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc", "Cn"), blacklist_characters="\x7f")
                    | st.sampled_from("&<>\"'\t\n\r"), min_size=1, max_size=12)


@settings(max_examples=200, deadline=None)
@given(name=_XML_TEXT, params=st.dictionaries(
    st.tuples(st.sampled_from(["plant", "controller"]), _XML_TEXT),
    st.one_of(st.tuples(st.just("Real"), st.floats(allow_nan=False, allow_infinity=False)),
              st.tuples(st.just("Integer"), st.integers(-2**31, 2**31 - 1)),
              st.tuples(st.just("Boolean"), st.booleans())), min_size=1, max_size=8),
       overridden=st.integers(0, 8))
def test_variant_ssv_is_the_text_lxml_gives_the_tree(name, params, overridden):
    """variant_ssv's text equals lxml's rendering of the merged set for any names (escaped
    characters, non-ASCII), types and values, whichever of them the variant overrides."""
    from studies.sweep import variant_ssv
    types: dict = {}
    base, values = {}, {}
    for i, ((comp, var), (vtype, value)) in enumerate(params.items()):
        types.setdefault(comp, {})[var] = vtype
        (values if i < overridden else base)[f"{comp}.{var}"] = value
    merged = {**base, **values}
    assert variant_ssv(name, base, values, types) == _lxml_parameter_set(name, merged, types)
