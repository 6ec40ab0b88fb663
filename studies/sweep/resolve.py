"""Variants resolved against an archive: names to ``component.variable`` (the archive's
:class:`~cosim.system.SystemInfo` resolves them), values the run would not use refused, stable ids
(archive content, base set, values) and each variant as an SSP parameter set."""
from __future__ import annotations

import functools
import hashlib
import json

from cosim.system import RUN_KEYS, archive_digest
from ssp.namespaces import NS, value_text

from ..parameters import check_variant
from .spec import MAX_VARIANTS, check_count


def variant_id(base_set: str, values: dict, archive: str = "") -> str:
    """Stable id of a variant: the same archive content (``archive``: its digest), base set and
    values give the same id (resume); a rebuilt archive gives new ids."""
    blob = json.dumps({"archive": archive, "base": base_set, "values": values}, sort_keys=True,
                      default=float)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def variant_ssv(name: str, base: dict, values: dict, types: dict) -> bytes:
    """The base set merged with the variant as one ParameterSet, names "component.variable",
    in sorted order: the text lxml's pretty printer gives that tree (tests/studies/test_sweep.py
    compares), built from one cached fragment a parameter value (a sweep writes a file a
    variant, and its variants share most of their values)."""
    merged = {**base, **{k: v for k, v in values.items() if k not in RUN_KEYS}}
    parts = [_SSV_HEAD.format(ns=NS["ssv"], name=_attribute(name))]
    for key in sorted(merged):
        comp, var = key.split(".", 1)
        vtype = types[comp][var]
        parts.append(_parameter_text(key, vtype, value_text(vtype, merged[key])))
    parts.append(_SSV_TAIL)
    return "".join(parts).encode("utf-8")


_SSV_HEAD = ("<?xml version='1.0' encoding='UTF-8'?>\n"
             '<ssv:ParameterSet xmlns:ssv="{ns}" version="1.0" name="{name}">\n  <ssv:Parameters>\n')
_SSV_TAIL = "  </ssv:Parameters>\n</ssv:ParameterSet>\n"
_ATTRIBUTE_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "\n": "&#10;", "\r": "&#13;",
                      "\t": "&#9;"}


def _attribute(text: str) -> str:
    """An attribute value escaped as lxml escapes it."""
    return "".join(_ATTRIBUTE_ESCAPES.get(c, c) for c in text)


@functools.lru_cache(maxsize=8192)
def _parameter_text(key: str, vtype: str, text: str) -> str:
    return (f'    <ssv:Parameter name="{_attribute(key)}">\n      <ssv:{vtype} value="{_attribute(text)}"/>\n'
            "    </ssv:Parameter>\n")


def plan_variants(system, variants, base_set, max_variants=MAX_VARIANTS, progress=None):
    """Qualified variants and their ids (in the given order), and the distinct ones to run:
    every name resolved and checked once, duplicates dropped in one pass."""
    check_count(len(variants), max_variants)
    digest = archive_digest(system.path)
    qualified, ids, distinct = [], [], {}
    for values in variants:
        q = system.resolve(values)
        check_variant(system, base_set, q)
        vid = variant_id(base_set, q, digest)
        qualified.append(q)
        ids.append(vid)
        distinct.setdefault(vid, q)
        if progress is not None:
            progress.update()
    return qualified, ids, distinct
