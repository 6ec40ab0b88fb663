"""``snake-cosim evidence``: measure the probes of the catalogue and write their records.

Without ``--write`` the records go to ``build/evidence.json`` (the committed
``docs/evidence.json`` is read, merged and left as it is); with ``--write`` they replace their
probes' records in ``docs/evidence.json``, atomically, once every probe asked for has run (an
interrupted run leaves the file as it was). A probe that fails writes each of its records as
failed, with the error: never dropped, never an older value kept in its place.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from ..options import AppendOnce
from .catalogue import TIERS, Probe
from .probes import catalogue
from .store import EVIDENCE, SCRATCH, inputs_hash, is_stale, load, provenance, save


@dataclass
class Context:
    """What the probes measure: the build's archives, and the other flavours made on demand."""
    ssp: Path
    tmp: Path

    @property
    def path_ssp(self) -> Path:
        """path_following.ssp beside the build's system.ssp."""
        return self.ssp.with_name("path_following.ssp")

    @property
    def obstacle_ssp(self) -> Path:
        """obstacle_aided.ssp beside the build's system.ssp."""
        return self.ssp.with_name("obstacle_aided.ssp")

    @cached_property
    def numpy_ssp(self) -> Path:
        """system.ssp of pythonfmu FMUs stepping the numpy model (the regression anchor's build)."""
        from studies.bench.common import light_build
        return light_build(self.tmp / "numpy", kernel="numpy")

    @cached_property
    def pythonfmu_ssp(self) -> Path:
        """system.ssp of the pythonfmu flavour (compiled kernels)."""
        from studies.bench.common import light_build
        return light_build(self.tmp / "pythonfmu")


def _base(probe: Probe, name: str, when: dict, digest: str) -> dict:
    """What every record of ``probe`` holds, measured or not."""
    spec = probe.records[name]
    return {"unit": spec.unit, "text": spec.text, "probe": probe.name, "command": probe.command,
            "inputs_sha256": digest, "measured": when}


def _record(probe: Probe, name: str, value, when: dict, digest: str) -> dict:
    base = _base(probe, name, when, digest)
    stats = value if isinstance(value, dict) else {"value": value}
    if stats.get("value") is None and stats.get("shown"):      # a result that is no number: "never"
        return {**base, "status": "ok", "value": None, "shown": str(stats["shown"])}
    number = stats.get("value")
    if number is None or not isinstance(number, (int, float)) or not math.isfinite(number):
        return {**base, "status": "failed", "error": f"no finite value measured ({number!r})"}
    return {**base, "status": "ok", **{k: float(v) if k != "n" else int(v) for k, v in stats.items()}}


def measure(probe: Probe, ctx: Context) -> dict:
    """The records of one probe: measured, or each failed with the error."""
    when, digest = provenance(), inputs_hash(probe.inputs)
    try:
        values = probe.measure(ctx)
    except Exception as exc:              # the record says what failed: it is never dropped
        error = f"{type(exc).__name__}: {exc}".strip()
        traceback.print_exc(file=sys.stderr)
        return {name: {**_base(probe, name, when, digest), "status": "failed", "error": error[:2000]}
                for name in probe.records}
    out = {}
    for name in probe.records:
        if name in values:
            out[name] = _record(probe, name, values[name], when, digest)
        else:
            out[name] = {**_record(probe, name, None, when, digest), "error": "not measured by its probe"}
    return out


def stale_probes(probes: list[Probe], data: dict) -> list[Probe]:
    """The probes one of whose records is missing, failed, or measured from other inputs."""
    records = data["records"]
    out = []
    for probe in probes:
        digest = inputs_hash(probe.inputs)
        if any(name not in records or records[name].get("status") != "ok" or is_stale(records[name], digest)
               for name in probe.records):
            out.append(probe)
    return out


def run(ssp, tiers=(), only=(), write=False, stale_only=False, progress=True, out: Path | None = None) -> dict:
    """Measure the selected probes; merge their records into the evidence file's and write it
    (``docs/evidence.json`` with ``write``, else ``out`` or build/evidence.json). Returns the
    merged data and the names of the failed records (``data["failed"]``)."""
    cat = catalogue()
    probes = cat.select(tiers, only)
    data = load(EVIDENCE)
    if stale_only:
        probes = stale_probes(probes, data)
    new: dict = {}
    with tempfile.TemporaryDirectory(prefix="evidence-") as tmp:
        ctx = Context(Path(ssp), Path(tmp))
        bar = _bar(probes, progress)
        for probe in probes:
            bar.set_description(probe.name)
            t0 = time.perf_counter()
            new.update(measure(probe, ctx))
            bar.update(probe_seconds(probe))
            bar.set_postfix_str(f"{probe.name} {time.perf_counter() - t0:.0f} s")
        bar.close()
    records = {k: v for k, v in data["records"].items() if k not in new and k in cat.specs()}
    data = {**data, "records": {**records, **new}}
    target = EVIDENCE if write else (out or SCRATCH)
    save(data, target)
    failed = sorted(k for k, v in new.items() if v["status"] != "ok")
    return {"data": data, "path": target, "measured": sorted(new), "failed": failed}


#: how long each probe takes here (seconds; the progress bar's estimate of the time left)
EXPECTED_S = {"regression": 40, "flavours": 15, "closed_loop": 5, "cross_tool": 120, "fit": 10,
              "path_following": 30,
              "model_exchange": 40, "routes": 240, "batch": 60, "fit_time": 20, "contact_loop": 60,
              "fresh_clone_run": 60, "fresh_clone_test": 720, "obstacles": 180, "design": 60,
              "ablations": 240}


def probe_seconds(probe: Probe) -> float:
    """How long ``probe`` takes here (the progress bar's weight), 30 s where unknown."""
    return EXPECTED_S.get(probe.name, 30)


def _bar(probes: list[Probe], progress: bool):
    from tqdm import tqdm
    return tqdm(total=sum(probe_seconds(p) for p in probes), unit="s", disable=not progress,
                bar_format="{desc:>18} {percentage:3.0f}%|{bar}| est. {remaining} left {postfix}",
                file=sys.stderr)


def create_command_parser(parser):
    """``evidence``: measure what the docs state."""
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--tier", action=AppendOnce, default=[], choices=TIERS,
                        help="measure this tier's probes (repeatable; without it, every tier)")
    parser.add_argument("--only", action=AppendOnce, default=[], metavar="PROBE",
                        help="measure only this probe (repeatable; see --list)")
    parser.add_argument("--stale", action="store_true",
                        help="only the probes with a record missing, failed or measured from other inputs")
    parser.add_argument("--write", action="store_true",
                        help="replace the probes' records in docs/evidence.json (without it: build/evidence.json)")
    parser.add_argument("--list", action="store_true", help="list the probes and their records, measure nothing")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    cat = catalogue()
    if args.list:
        for probe in cat.select(args.tier, args.only):
            print(f"{probe.name} ({probe.tier}): {probe.what}")
            for name, spec in probe.records.items():
                print(f"  {name} [{spec.unit}] {spec.text}")
        return
    cat.select(args.tier, args.only)            # an unknown name is refused before any build
    ensure_built(args.ssp)
    result = run(args.ssp, args.tier, args.only, write=args.write, stale_only=args.stale,
                 progress=not args.no_progress and sys.stderr.isatty())
    records = result["data"]["records"]
    for name in result["measured"]:
        r = records[name]
        if r["status"] != "ok":
            shown = f"FAILED: {r['error']}"
        else:
            shown = r["shown"] if r["value"] is None else f"{r['value']:.6g} {r['unit']}"
        print(f"{name}: {shown}")
    print(f"{len(result['measured'])} records measured, {len(result['failed'])} failed; written to {result['path']}")
    if result["failed"]:
        raise ValueError(f"{len(result['failed'])} records failed (written as failed): "
                         f"{', '.join(result['failed'][:5])}{' ...' if len(result['failed']) > 5 else ''}")
