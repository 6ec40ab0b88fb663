"""Hypothesis fuzzing of what users type: sweep grid specs, sweep CSV files, and the run command's
arguments. Each input either parses or ends in a ValueError (one line ``error: ...`` and exit 2
from the CLI) - never another exception or a traceback."""
from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from snake_cli.main import main
from studies.sweep import parse_grid, read_variants_file

TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(spec=st.one_of(TEXT, st.builds(lambda n, a, b, k: f"{n}={a}:{b}:{k}", TEXT, TEXT, TEXT, TEXT),
                      st.builds(lambda n, v: f"{n}={v}", TEXT, TEXT)))
def test_grid_specs_parse_or_say_why(spec):
    try:
        name, values = parse_grid(spec)
    except ValueError as exc:
        assert str(exc).startswith("grid ")
    else:
        assert name and values


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(st.lists(st.one_of(TEXT, st.floats(allow_nan=False).map(repr)), max_size=4),
                     min_size=1, max_size=5))
def test_variant_files_parse_or_name_file_and_line(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("f") / "v.csv"
    path.write_text("\n".join(",".join(c.replace(",", ";").replace("\n", " ").replace("\r", " ")
                                       .replace('"', "'") for c in row) for row in rows) + "\n")
    try:
        variants = read_variants_file(path)
    except ValueError as exc:
        assert str(exc).startswith(str(path))
    else:
        assert all(isinstance(v, dict) for v in variants)


ARG = st.one_of(st.sampled_from(["--stop", "--step", "--start", "-v", "--set", "--out"]), TEXT,
                st.floats(allow_nan=True, allow_infinity=True).map(repr))


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(args=st.lists(ARG, max_size=6))
def test_run_arguments_end_in_one_clear_line(ssp_path, tmp_path_factory, args):
    """In-process: the CLI returns 0, or 2 with one line 'error: ...' on stderr (argparse's own
    usage errors exit 2 through SystemExit, also with one 'error:' line)."""
    out_dir = tmp_path_factory.mktemp("run")
    argv = ["run", str(ssp_path), "--stop", "0.05", *args]
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()), \
            contextlib.chdir(out_dir):
        try:
            code = main(argv)
        except SystemExit as exc:          # argparse: bad option or missing value
            code = exc.code
    text = stderr.getvalue()
    assert code in (0, 2), text
    if code == 2:
        assert "Traceback" not in text and any(ln.startswith(("error: ", "usage:")) or "error:" in ln
                                               for ln in text.splitlines())


# ----------------------------------------------------------------------------- hostile input, more cases
#: encodings a sweep file may arrive in: UTF-8 with or without the spreadsheet BOM work; the
#: others either decode as UTF-8 by chance or are refused naming the file
ENCODINGS = ("utf-8", "utf-8-sig", "utf-16", "utf-32", "latin-1", "cp1252")
NAMES = st.one_of(st.sampled_from(["alpha", "beta", "plant.c_n", "controller.Kp_phi", "m[2]",
                                   "outer_loop", "stop_time", "step_size", "wingspan", ""]), TEXT)
CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.sampled_from(["true", "false", "", " 0.5 ", "1e308", "-1e-320", "0x10"]), TEXT)


def _csv_text(header, rows):
    clean = lambda c: c.replace(",", ";").replace("\n", " ").replace("\r", " ").replace('"', "'")
    return "\n".join(",".join(clean(c) for c in row) for row in [header, *rows]) + "\n"


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=st.lists(NAMES, min_size=1, max_size=4), rows=st.lists(st.lists(CELLS, max_size=5),
       max_size=4), encoding=st.sampled_from(ENCODINGS))
def test_sweep_files_in_any_encoding_resolve_or_name_the_file(ssp_path, tmp_path_factory, header,
                                                               rows, encoding):
    """A CSV sweep file of random header, cells and encoding: its variants hold numbers and
    booleans only and resolve against the archive, or the error names the file (reading) or the
    user's name or value (resolving)."""
    from cosim.system import cached_system
    from studies.sweep import plan_variants
    path = tmp_path_factory.mktemp("enc") / "v.csv"
    try:
        path.write_bytes(_csv_text(header, rows).encode(encoding))
    except UnicodeEncodeError:
        return                                   # text this encoding cannot hold
    try:
        variants = read_variants_file(path)
    except ValueError as exc:
        assert str(exc).startswith(str(path)), exc
        return
    for variant in variants:
        assert all(isinstance(v, (bool, float)) and (isinstance(v, bool) or math.isfinite(v))
                   for v in variant.values()), variant
    try:
        plan_variants(cached_system(ssp_path), variants, "closed_loop")
    except ValueError as exc:
        assert any(repr(k) in str(exc) or k in str(exc) for v in variants for k in v), exc


TOML_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.booleans(),
                        TEXT, st.lists(st.integers(), max_size=3))


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, (int, list)):
        return repr(v)
    return json.dumps(v)


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tables=st.lists(st.dictionaries(st.sampled_from(["alpha", "beta", "v_ref", "m[1]"]),
                                       TOML_VALUES, max_size=3), max_size=3))
def test_toml_sweep_files_hold_numbers_or_name_file_variant_and_value(tmp_path_factory, tables):
    path = tmp_path_factory.mktemp("toml") / "v.toml"
    path.write_text("".join("[[variant]]\n" + "".join(f'"{k}" = {_toml_value(v)}\n'
                                                     for k, v in t.items()) for t in tables))
    try:
        variants = read_variants_file(path)
    except ValueError as exc:
        assert str(exc).startswith(str(path)), exc
    else:
        assert all(isinstance(v, (bool, int, float)) and (isinstance(v, bool) or math.isfinite(v))
                   for variant in variants for v in variant.values())


#: float extremes and text a user may type after -v NAME=
EXTREMES = st.one_of(st.sampled_from(["1e308", "-1e308", "5e-324", "-5e-324", "1e-320", "inf", "-inf",
                                      "nan", "0", "-0.0", "1e20", "-1", "true", "false", "abc", ""]),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.integers(min_value=-2 ** 70, max_value=2 ** 70).map(str))


@functools.lru_cache(maxsize=4)
def _parameters_of(path) -> list[str]:
    from cosim.system import cached_system
    return sorted(f"{c}.{n}" for c, names in cached_system(path).parameter_types().items() for n in names)


def _one_run(argv, out_dir):
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()), \
            contextlib.chdir(out_dir), warnings.catch_warnings():
        warnings.simplefilter("always")         # a warning must not hide behind the registry
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, stderr.getvalue()


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), archive=st.sampled_from(["ssp", "path_following_ssp"]))
def test_any_value_of_any_parameter_runs_or_is_one_line_naming_it(built, tmp_path_factory, data,
                                                                    archive):
    """-v COMPONENT.PARAMETER=VALUE for every parameter of every FMU of both archives, values up
    to the float range's extremes: a valid result (exit 0), or exit 2 with one 'error:' line
    that names the parameter - never a traceback or a numpy warning."""
    path = str(built[archive])
    name = data.draw(st.sampled_from(_parameters_of(path)), label="name")
    value = data.draw(EXTREMES, label="value")
    code, text = _one_run(["run", path, "--stop", "0.03", "-v", f"{name}={value}"],
                          tmp_path_factory.mktemp("v"))
    assert "Traceback" not in text and "Warning" not in text, text
    assert code in (0, 2), text
    if code == 2:
        lines = [ln for ln in text.splitlines() if ln.startswith("error: ")]
        assert len(lines) == 1, text
        assert name.split(".", 1)[1].split("[")[0] in lines[0] or value in lines[0], lines[0]
