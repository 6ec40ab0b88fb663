"""What a sweep is made of, as users give it: grid axes (``name=start:stop:num``, lists),
their Cartesian product, and sweep files (CSV, TOML), each checked before anything is built."""
from __future__ import annotations

import itertools
import math
from pathlib import Path

from cosim.records import read_csv_table, read_text_file
from fmu_framework.numbers import read_number, read_whole_number

#: most variants a sweep builds unless told otherwise (``max_variants``, ``--max-variants``)
MAX_VARIANTS = 100_000
#: default wall-time limit of one variant [s]: generous (a 20 s run takes a fraction of a second)
VARIANT_TIME_LIMIT = 600.0
#: statuses ``retry_failed`` runs again on resume
RETRIED = ("timeout", "error", "failed")


def parse_grid(spec: str, max_points: int = MAX_VARIANTS):
    """``name=start:stop:num`` (inclusive, num points) or ``name=v1,v2,...`` -> (name, values);
    an axis of more than ``max_points`` points is refused before it is built."""
    name, sep, rhs = spec.partition("=")
    if not sep or not name.strip() or not rhs.strip():
        raise ValueError(f"grid {spec!r}: expected name=start:stop:num or name=v1,v2,...")
    try:
        if ":" in rhs:
            start, stop, num = rhs.split(":")
            num = read_whole_number(num)
            if num < 1:
                raise ValueError
            if num > max_points:
                raise OverflowError
            # linspace's points rounded to 12 digits: 0.6, not 0.6000000000000001, in files
            import numpy as np  # here: the sweep command starts its workers before numpy loads
            values = [float(f"{v:.12g}") for v in np.linspace(read_number(start), read_number(stop), num)]
        else:
            values = [_value(v) for v in rhs.split(",")]
    except OverflowError:
        raise ValueError(f"grid {spec!r}: {num} points, at most {max_points} variants (raise the "
                         "limit with --max-variants)") from None
    except ValueError:
        raise ValueError(f"grid {spec!r}: values must be numbers (start:stop:num with num >= 1, "
                         "or a comma-separated list)") from None
    if not all(isinstance(v, bool) or math.isfinite(v) for v in values):
        raise ValueError(f"grid {spec!r}: values must be finite numbers")
    twice = next((v for k, v in enumerate(values) if v in values[:k]), None)
    if twice is not None:
        raise ValueError(f"grid {spec!r}: {twice!r} is given twice (the sweep would run one variant "
                         "twice): give each value once")
    return name.strip(), values


def _value(text):
    """A grid's or a CSV cell's value: true/false, or a number by the one grammar
    (fmu_framework.numbers); blanks around it are the file's, not the number's."""
    text = str(text).strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return read_number(text)


def grid(axes, max_variants: int = MAX_VARIANTS) -> list[dict]:
    """Cartesian product of {name: values} (or a list of (name, values)), first name slowest.
    Its size is checked before anything is built: at most ``max_variants``."""
    axes = list(axes.items()) if isinstance(axes, dict) else list(axes)
    names = [n for n, _ in axes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"grid axis {twice[0]!r} is given twice")
    check_count(math.prod(len(v) for _, v in axes), max_variants,
                " x ".join(f"{len(v)} {n}" for n, v in axes))
    return [dict(zip(names, combo)) for combo in itertools.product(*[v for _, v in axes])]


def check_workers(workers, what: str = "workers") -> None:
    """ValueError naming ``what`` unless ``workers`` is None or a whole number >= 1."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"{what}={workers!r} is invalid: it must be a whole number of processes >= 1")


def check_count(count: int, max_variants: int, what: str = ""):
    """ValueError giving the count when a sweep would have more than ``max_variants``."""
    if count > max_variants:
        raise ValueError(f"the sweep would have {count} variants{f' ({what})' if what else ''}: "
                         f"at most {max_variants}; raise the limit with --max-variants")


def read_variants_file(path) -> list[dict]:
    """Variants from a CSV (header = names, one row per variant with a cell for every column;
    an empty cell keeps the base set's value) or a TOML file (``[[variant]]`` tables of name =
    number or true/false)."""
    path = Path(path)
    if path.suffix.lower() == ".toml":
        return _toml_variants(path, read_text_file(path, "variants file"))
    table = read_csv_table(path, "parameter names", "variants file")
    variants = [_csv_variant(table, line, row) for line, row in table.rows]
    return _once_each(path, variants, [f"line {line}" for line, _ in table.rows])


def _once_each(path, variants: list[dict], where: list[str]) -> list[dict]:
    """``variants``, refusing one that repeats another (a sweep counts each variant once)."""
    seen: dict = {}
    for variant, at in zip(variants, where):
        key = tuple(sorted((k, float(v)) for k, v in variant.items()))
        if key in seen:
            raise ValueError(f"{path}, {at}: the variant of {seen[key]} again (a sweep runs each "
                             "variant once): give each variant once")
        seen[key] = at
    return variants


def _csv_variant(table, line, row) -> dict:
    variant = {}
    for column, (name, text) in enumerate(zip(table.header, row)):
        where = table.where(line, column)
        if text.strip() == "":
            continue                      # an empty cell, written as such: the base set's value
        try:
            variant[name] = _value(text)
        except ValueError:
            raise ValueError(f"{where}: {text.strip()!r} is not a number or true/false") from None
        if not isinstance(variant[name], bool) and not math.isfinite(variant[name]):
            raise ValueError(f"{where}: {text.strip()!r} is not a finite number")
    return variant


def _toml_variants(path, text) -> list[dict]:
    import tomllib
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    rows = data.get("variant")
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ValueError(f"{path}: expected [[variant]] tables")
    for k, row in enumerate(rows, start=1):
        for name, value in row.items():
            if isinstance(value, bool):
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{path}, variant {k}: {name} = {value!r} is not a finite number "
                                 "or true/false")
    return _once_each(path, [dict(r) for r in rows], [f"variant {k}" for k in range(1, len(rows) + 1)])
