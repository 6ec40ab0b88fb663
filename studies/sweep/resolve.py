"""Variants resolved against an archive: names to ``component.variable`` (the archive's
:class:`~cosim.system.SystemInfo` resolves them), values the run would not use refused, stable ids
(archive content, base set, values) and each variant as an SSP parameter set."""
from __future__ import annotations

import hashlib
import json

from cosim.system import RUN_KEYS, archive_digest
from ssp.package import NS, SSV, value_text

from ..parameters import check_variant
from .spec import MAX_VARIANTS, check_count


def variant_id(base_set: str, values: dict, archive: str = "") -> str:
    """Stable id of a variant: the same archive content (``archive``: its digest), base set and
    values give the same id (resume); a rebuilt archive gives new ids."""
    blob = json.dumps({"archive": archive, "base": base_set, "values": values}, sort_keys=True,
                      default=float)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def variant_ssv(name: str, base: dict, values: dict, types: dict) -> bytes:
    """The base set merged with the variant as one ParameterSet, names "component.variable"."""
    from lxml import etree
    merged = {**base, **{k: v for k, v in values.items() if k not in RUN_KEYS}}
    root = etree.Element(f"{SSV}ParameterSet", nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    params = etree.SubElement(root, f"{SSV}Parameters")
    for key in sorted(merged):
        comp, var = key.split(".", 1)
        p = etree.SubElement(params, f"{SSV}Parameter", name=key)
        vtype = types[comp][var]
        etree.SubElement(p, f"{SSV}{vtype}", value=value_text(vtype, merged[key]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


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
